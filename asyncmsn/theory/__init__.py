"""Linear stability of the sampled spring law, for the systems the simulator runs.

Modules, each depending only on those above it:

* :mod:`~asyncmsn.theory.linear`: the tangent stiffness ``K``, the per-mode closed forms of the
  synchronous ZOH, the per-mode latency map, the continuous-inner-loop ``neighbours`` map;
* :mod:`~asyncmsn.theory.equilibrium`: relaxation to the nearby equilibrium, rigid motions;
* :mod:`~asyncmsn.theory.network`: the linearised fleet event by event (held packets);
* :mod:`~asyncmsn.theory.lifted`: exact one-period maps of synchronous beacons, every hold,
  constant latency, inner loop at ``control_rate``;
* :mod:`~asyncmsn.theory.montecarlo`: Lyapunov exponents of the random event-driven systems
  (jitter, random latency, loss);
* :mod:`~asyncmsn.theory.loss`: mean-square stability under i.i.d. per-copy loss;
* :mod:`~asyncmsn.theory.scenario`: what a scenario's configuration runs, as one model.
"""

from asyncmsn.theory.linear import *  # noqa: F403
from asyncmsn.theory.linear import __all__ as _linear_all

__all__ = list(_linear_all)

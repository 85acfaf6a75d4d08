"""Deployment control laws behind one interface, chosen by ``controller.kind``.

* ``spring`` (:mod:`asyncmsn.control.spring`): the paper's virtual springs, eq. 4.
* ``lloyd`` (:mod:`asyncmsn.control.lloyd`): to the centroid of the own limited-range Voronoi
  cell (Cortés, Martínez, Karataş and Bullo 2004; Cortés, Martínez and Bullo 2005).
* ``repulsive`` (:mod:`asyncmsn.control.repulsive`): inverse-square repulsion from neighbours
  and obstacles with viscous damping (Howard, Matarić and Sukhatme 2002).

A law is any object of the :class:`ControlLaw` shape. The fleet calls
``control(own_id, own, velocity, nbr_ids, nbr_pos)`` at every update and inner-loop tick, so
every law runs under the same holds, radio, faults and logging; only a law with
``compiled = True`` (the spring law, which also carries ``k``, ``c``, ``kv``) may run through
the fused compiled kernel.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Protocol

import numpy as np

from asyncmsn.control.lloyd import LloydLaw
from asyncmsn.control.repulsive import RepulsiveLaw
from asyncmsn.control.spring import SpringLaw

if TYPE_CHECKING:
    from asyncmsn.config.models import ControllerConfig
    from asyncmsn.geometry.coverage import Region

__all__ = ["ControlLaw", "LloydLaw", "RepulsiveLaw", "SpringLaw", "make_law"]


class ControlLaw(Protocol):
    """What the fleet and the metrics need of a law.

    Attributes:
        compiled: Whether ``kernels.spring_update`` implements the law (then it also has the
            spring gains ``k``, ``c``, ``kv``); false runs the fleet's generic path.
        kv: Velocity damping in 1/s.
    """

    compiled: bool
    kv: float

    def control(
        self,
        own_id: int,
        own: np.ndarray,
        velocity: np.ndarray,
        nbr_ids: np.ndarray,
        nbr_pos: np.ndarray,
    ) -> np.ndarray:
        """The input u of robot ``own_id`` at ``own`` (m) with ``velocity`` (m/s), m/s², (2,)."""
        ...

    def potential_energy(self, positions: np.ndarray, edges: np.ndarray) -> float:
        """The law's potential over the undirected ``edges`` in use, m²/s² (unit mass)."""
        ...


def make_law(
    controller: ControllerConfig, region: Region | None = None, radio_range: float = math.inf
) -> ControlLaw:
    """The law a ``controller`` section selects.

    Args:
        controller: The validated ``controller`` section.
        region: The convex region ``lloyd`` cells are clipped to, or ``None`` (only the
            visibility disc). Unused by the other kinds. Default ``None``.
        radio_range: Radio range in metres; ``lloyd``'s radius defaults to half of it.
            Default ``inf``.

    Returns:
        A :class:`SpringLaw`, :class:`LloydLaw` or :class:`RepulsiveLaw`.
    """
    if controller.kind == "lloyd":
        settings = controller.lloyd
        radius = settings.radius if settings.radius is not None else radio_range / 2
        return LloydLaw(settings.kp, controller.kv, radius, region)
    if controller.kind == "repulsive":
        settings = controller.repulsive
        return RepulsiveLaw(
            settings.gain, controller.kv, settings.obstacle_gain, settings.min_distance
        )
    return SpringLaw(controller.k, controller.c, controller.kv)

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from asyncmsn.robot.state import Kinematics


@given(
    p=st.tuples(st.floats(-100, 100), st.floats(-100, 100)),
    v=st.tuples(st.floats(-10, 10), st.floats(-10, 10)),
    u=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    t1=st.floats(0, 5),
    t2=st.floats(0, 5),
)
def test_closed_form_advance_is_exact_double_integrator(p, v, u, t1, t2):
    kin = Kinematics(np.array([p]))
    kin.v[0], kin.u[0] = v, u
    t_end = t1 + t2
    expected_p = np.array(p) + np.array(v) * t_end + 0.5 * np.array(u) * t_end**2
    expected_v = np.array(v) + np.array(u) * t_end
    np.testing.assert_allclose(kin.positions_at(t_end)[0], expected_p, atol=1e-9)
    np.testing.assert_allclose(kin.position_of(0, t_end), expected_p, atol=1e-9)
    # Advancing in two steps (an event in between that does not change u) is the same motion.
    kin.advance(0, t1)
    kin.advance(0, t_end)
    np.testing.assert_allclose(kin.p[0], expected_p, atol=1e-9)
    np.testing.assert_allclose(kin.v[0], expected_v, atol=1e-9)


def test_stop_freezes_robot():
    kin = Kinematics(np.zeros((2, 2)))
    kin.v[:] = 1.0
    kin.stop(0, 2.0)
    np.testing.assert_allclose(kin.positions_at(10.0)[0], [2.0, 2.0])
    np.testing.assert_allclose(kin.positions_at(10.0)[1], [10.0, 10.0])

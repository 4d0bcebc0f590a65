"""The steering characteristic's nonlinear term written from the Nomoto equations, for the tests' ODEs.

First order T r' + H(r) = K delta: r' gets -(H(r) - n1 r) / T; second order T1 T2 r'' + (T1 + T2) r'
+ H(r) = K (delta + T3 delta') with x3 = r' - K T3 / (T1 T2) delta: x3' gets -(H(r) - r) / (T1 T2).
Independent of plant.dynamics' coefficients (it uses only the model's own H, plant.nomoto).
"""

import plant


def add_characteristic(d, x, ship):
    """Add the nonlinear part of ``ship``'s characteristic at the state x ([psi, r, x3, ...]) to d = x'."""
    st = ship.steering
    excess = st.characteristic(x[1]) - st.n1 * x[1]
    if isinstance(st, plant.NomotoFirstOrder):
        d[1] -= excess / st.T
    else:
        d[2] -= excess / (st.T1 * st.T2)
    return d

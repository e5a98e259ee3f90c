"""The ekf's wheel-speed gate lets a lasting change through, in one step (``ekf_update.measure``).

A wheel speed that stays off is gated at most ``MAX_REJECT`` cycles; then its state is opened
by the change, so the filter follows it in the cycle that takes it instead of crawling
towards it (and being gated again). On synthetic steady straight driving (``ekf_cycle`` alone).
"""

from __future__ import annotations

from vecu.ecu.observer import load_params, new_input, new_output, new_state
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.ekf import ekf_cycle
from vecu.ecu.observer.ekf_slots import KW, XK
from vecu.ecu.observer.uio import steering_to_road_wheel

R = 0.344  # [m] rolling radius of cr_vehicle2


def test_a_lasting_change_is_followed_in_the_cycle_that_takes_it():
    p = load_params("cr_vehicle2").to_array()
    x, u, y = new_state(), new_input(), new_output()
    u[S.OMEGA : S.OMEGA + 4] = 20.0 / R
    steering_to_road_wheel(0.0, p, u)
    for _ in range(100):
        ekf_cycle(x, u, p, y, False)
    u[S.OMEGA + 2] += 5.0  # 1.7 m/s, and it stays
    gated = 0
    ekf_cycle(x, u, p, y, False)
    while y[S.GATED + 2] == 1.0 and gated < 10:
        gated += 1
        ekf_cycle(x, u, p, y, False)
    assert gated <= 3, f"gated {gated} cycles in a row: a lasting change must be taken"
    err = abs(x[XK + KW + 2] - u[S.OMEGA + 2])
    assert err < 0.5, f"wheel RL still {err:.2f} rad/s off in the cycle that took the change"

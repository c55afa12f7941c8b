"""Eq. (10) of the paper against values worked out by hand, with C semantics (section 5.1)."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from nxtsim.learning.fixedpoint import (
    FP_DEFAULT,
    c_div,
    from_fixed,
    int_range,
    q_update_fixed,
    q_update_fixed_terms,
    q_update_float,
    to_fixed,
    wrap_int,
)

ALPHA = 200  # 0.02 * FP
GAMMA_09 = 9000  # 0.9 * FP
R1 = 10000  # reward 1 * FP


def test_c_div_truncates_toward_zero_not_floor():
    assert c_div(7, 2) == 3
    assert c_div(-7, 2) == -3 and (-7) // 2 == -4
    assert c_div(7, -2) == -3
    assert c_div(-7, -2) == 3
    assert c_div(-12093200, 10000) == -1209  # floor would give -1210
    with pytest.raises(ZeroDivisionError):
        c_div(1, 0)


@given(st.integers(-(2**40), 2**40), st.integers(-(2**20), 2**20).filter(lambda b: b != 0))
def test_c_div_matches_c_identity(a, b):
    q = c_div(a, b)
    r = a - q * b
    assert abs(r) < abs(b)
    assert r == 0 or (r > 0) == (a > 0)  # C99: the remainder takes the dividend's sign


def test_wrap_int_twos_complement():
    lo, hi = int_range(32)
    assert (lo, hi) == (-(2**31), 2**31 - 1)
    assert wrap_int(hi) == hi
    assert wrap_int(hi + 1) == lo
    assert wrap_int(lo - 1) == hi
    assert wrap_int(2**32 + 5) == 5
    assert wrap_int(300, bits=8) == 44
    assert wrap_int(-129, bits=8) == 127


def test_to_fixed_rounds_half_away_from_zero():
    assert to_fixed(0.02) == 200
    assert to_fixed(0.9) == 9000
    assert to_fixed(0.99) == 9900
    assert to_fixed(-0.7) == -7000
    assert to_fixed(-0.2) == -2000
    assert to_fixed(0.00005) == 1
    assert to_fixed(-0.00005) == -1
    assert to_fixed(0.00004) == 0
    assert to_fixed(2.5, fp=1) == 3 and to_fixed(-2.5, fp=1) == -3
    assert from_fixed(99051) == pytest.approx(9.9051)


def test_first_updates_by_hand():
    # Q=0, R=1, V=0: (9800*0)/FP + 200*(10000 + 0)/FP = 200
    assert q_update_fixed(0, R1, 0, ALPHA, GAMMA_09) == (200, [])
    # Q=V=200: 9800*200/FP = 196; 9000*200/FP = 180; 200*10180/FP = 203.6 -> 203; 196 + 203 = 399
    assert q_update_fixed(200, R1, 200, ALPHA, GAMMA_09) == (399, [])


def test_negative_q_truncation_differs_from_floor():
    # Q=V=-0.1234, R=-0.7: 9800*-1234 = -12093200 -> -1209 (floor: -1210)
    # 9000*-1234 = -11106000 -> -1110 (floor: -1111); -7000-1110 = -8110; 200*-8110 = -1622000 -> -162
    new_q, ov = q_update_fixed(-1234, -7000, -1234, ALPHA, GAMMA_09)
    assert new_q == -1209 + -162 == -1371
    assert ov == []
    floor_q = (9800 * -1234) // 10000 + (200 * (-7000 + (9000 * -1234) // 10000)) // 10000
    assert floor_q == -1373 != new_q


def test_wrap_at_2_pow_31_in_one_minus_alpha_times_q():
    # 9800 * 219130 = 2_147_474_000 fits; 9800 * 219132 = 2_147_493_600 > 2**31 - 1
    assert q_update_fixed(219130, 0, 0, ALPHA, GAMMA_09) == (214747, [])
    new_q, ov = q_update_fixed(219132, 0, 0, ALPHA, GAMMA_09)
    assert len(ov) == 1
    assert ov[0].term == "(FP-alpha)*Q"
    assert ov[0].exact == 2_147_493_600
    assert ov[0].wrapped == 2_147_493_600 - 2**32 == -2_147_473_696
    assert new_q == c_div(-2_147_473_696, FP_DEFAULT) == -214747  # carried on, never saturated
    # with 64-bit longs the same update is exact
    assert q_update_fixed(219132, 0, 0, ALPHA, GAMMA_09, bits=64) == (214749, [])


def test_terms_report_exact_values():
    _, _, terms = q_update_fixed_terms(200, R1, 200, ALPHA, GAMMA_09)
    assert terms["FP-alpha"] == 9800
    assert terms["(FP-alpha)*Q"] == 1_960_000
    assert terms["gamma*V"] == 1_800_000
    assert terms["R+gamma*V/FP"] == 10180
    assert terms["alpha*(R+gamma*V/FP)"] == 2_036_000
    assert terms["sum"] == 399


def _self_loop(gamma_fp: int, steps: int, bits: int = 32):
    """Q of a single state whose only action loops back with R = 1 (so V(s') = Q)."""
    q = 0
    events = []
    for step in range(1, steps + 1):
        before = q
        q, ov = q_update_fixed(q, R1, q, ALPHA, gamma_fp, bits=bits)
        events.extend((step, before, o) for o in ov)
        if q == before and not ov:
            break
    return q, events


def test_gamma_099_overflows_once_q_passes_about_21_9():
    _, events = _self_loop(to_fixed(0.99), 5000)
    assert events, "gamma = 0.99 with R = 1 must overflow a 32-bit long"
    step, q_before, first = events[0]
    # gamma*V = 9900*V overflows at V > 21.69, (FP-alpha)*Q = 9800*Q at Q > 21.91
    assert 21.6 < from_fixed(q_before) < 22.0
    assert first.term in {"gamma*V", "(FP-alpha)*Q"}
    assert first.exact > 2**31 - 1 and first.wrapped < 0
    # the (FP-alpha)*Q product itself crosses 2**31 - 1 between 21.9130 and 21.9132
    assert q_update_fixed(219130, R1, 0, ALPHA, 9900)[1] == []
    assert [o.term for o in q_update_fixed(219132, R1, 0, ALPHA, 9900)[1]] == ["(FP-alpha)*Q"]


def test_gamma_09_never_overflows_and_settles_below_10():
    q, events = _self_loop(GAMMA_09, 100_000)
    assert events == []
    # truncating division stalls Q below R/(1-gamma) = 10
    assert 9.90 < from_fixed(q) < 9.91
    # float eq. (9) on the same loop reaches 10
    qf = 0.0
    for _ in range(20000):
        qf = q_update_float(qf, 1.0, qf, 0.02, 0.9)
    assert qf == pytest.approx(10.0, abs=1e-6)


def test_float_update_formula():
    assert q_update_float(0.0, 1.0, 0.0, 0.02, 0.9) == pytest.approx(0.02)
    assert q_update_float(2.0, -0.7, 5.0, 0.5, 0.9) == pytest.approx(0.5 * 2.0 + 0.5 * (-0.7 + 4.5))

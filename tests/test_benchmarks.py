"""The benchmarks' helpers (benchmarks/): interval strings against hand-computed values, method names."""

import pytest

from benchmarks.report import mean_with_ci, rate_with_ci


def test_rate_with_ci_is_the_wilson_interval():
    # 2 of 4: centre 0.5, half-width 1.96 * sqrt(1/16 + 1.96^2/64) / (1 + 1.96^2/4) = 0.350
    assert rate_with_ci(0.5, 4) == "0.500 [0.150, 0.850]"
    assert rate_with_ci(1.0, 100) == "1.000 [0.963, 1.000]"


def test_rate_with_ci_refuses_no_episodes():
    with pytest.raises(ValueError, match="n must be positive"):
        rate_with_ci(0.5, 0)


def test_mean_with_ci_is_the_student_t_interval_clipped_to_its_bounds():
    # mean 0.95, sd 0.05, t(0.975, 2) = 4.3027: half-width 0.1242, the upper bound clipped to 1
    assert mean_with_ci([0.9, 1.0, 0.95]) == "0.950 [0.826, 1.000]"
    # mean 150, sd 70.71, t(0.975, 1) = 12.706: half-width 635.3, unclipped
    assert mean_with_ci([100, 200], digits=0, bounds=None) == "150 [-485, 785]"
    assert mean_with_ci([0.5]) == "0.500"


def test_with_stall_takeover_adds_the_switch_once():
    from benchmarks.mission_learned import with_stall_takeover

    assert with_stall_takeover("meancrft") == "meancrft+stall_takeover"
    assert with_stall_takeover("meancrft+zone_order") == "meancrft+zone_order+stall_takeover"
    assert with_stall_takeover("meancrft+stall_takeover") == "meancrft+stall_takeover"
    assert with_stall_takeover("meancrft_plus") == "meancrft_plus"
    assert with_stall_takeover("iadrl") == "iadrl"

"""Strength indices of the soil lab tests (workbench.analysis.strength): exact on synthetic curves."""
import math

import numpy as np
import pytest

from workbench.analysis.strength import (brazilian_tensile_strength, interval_forces, mohr_coulomb,
                                         peak_and_residual, section_stress, uniaxial_strength)
from workbench.errors import UserError


def test_interval_forces_differentiate_the_cumulative_impulse():
    t = np.array([0.0, 0.1, 0.3, 0.6])
    impulse = np.column_stack([2.0 * t, -5.0 * t**2])
    mid, force = interval_forces(t, impulse)
    assert mid == pytest.approx([0.05, 0.2, 0.45])
    assert force[:, 0] == pytest.approx([2.0, 2.0, 2.0])
    assert force[:, 1] == pytest.approx(-5.0 * (t[1:] + t[:-1]))  # (t1^2 - t0^2) / (t1 - t0)
    with pytest.raises(ValueError):
        interval_forces(np.array([0.0, 0.0]), np.zeros((2, 2)))


def test_a_section_force_over_length_and_thickness_is_the_stress():
    assert section_stress(8.0, 0.2, 0.008) == pytest.approx(5000.0)
    with pytest.raises(UserError, match="positive length"):
        section_stress(1.0, 0.0, 0.01)


def test_peak_is_a_running_mean_and_residual_the_tail_mean():
    x = np.linspace(0.0, 0.02, 101)
    tau = np.where(x < 0.005, 1000 * x / 0.005, 1000 - 300 * np.minimum((x - 0.005) / 0.005, 1.0))
    tau_spiked = tau.copy()
    tau_spiked[80] = 2000.0  # one noisy sample is no peak
    clean = peak_and_residual(x, tau)
    assert peak_and_residual(x, tau_spiked)["peak_shear_stress"] == clean["peak_shear_stress"]
    assert clean["peak_shear_stress"] == pytest.approx(1000.0, rel=0.05)
    assert clean["peak_displacement"] == pytest.approx(0.005, abs=0.0005)
    assert clean["residual_shear_stress"] == pytest.approx(700.0) and clean["residual_shear_stress_sd"] == 0.0


def test_mohr_coulomb_recovers_angle_and_cohesion_with_their_errors():
    sigma = np.array([5e3, 10e3, 15e3, 20e3])
    tau = 2e3 + sigma * math.tan(math.radians(30.0))
    fit = mohr_coulomb(sigma, tau)
    assert fit["friction_angle"] == pytest.approx(30.0) and fit["cohesion"] == pytest.approx(2e3)
    assert fit["friction_angle_error"] == pytest.approx(0.0, abs=1e-9) and fit["fit_r2"] == pytest.approx(1.0)
    noisy = mohr_coulomb(sigma, tau + np.array([100.0, -100.0, -100.0, 100.0]))
    # the residuals are orthogonal to the fit's columns: the line stays, and its errors are the textbook ones
    assert noisy["friction_angle"] == pytest.approx(30.0) and noisy["cohesion"] == pytest.approx(2e3)
    s_err = math.sqrt(4 * 100.0**2 / 2 / ((sigma - sigma.mean()) ** 2).sum())
    assert noisy["friction_angle_error"] == pytest.approx(math.degrees(s_err / (1 + math.tan(math.radians(30))**2)))
    assert noisy["cohesion_error"] > 0 and noisy["fit_r2"] < 1.0


def test_mohr_coulomb_needs_three_tests_at_two_stresses():
    with pytest.raises(UserError, match="at least 3 tests"):
        mohr_coulomb([5e3, 10e3], [3e3, 6e3])
    with pytest.raises(UserError, match="at least 3 tests"):
        mohr_coulomb([5e3, 5e3, 5e3], [3e3, 3.1e3, 2.9e3])


def test_brazilian_and_uniaxial_strengths():
    assert brazilian_tensile_strength(10.0, 0.1, 0.008) == pytest.approx(2 * 10.0 / (math.pi * 0.1 * 0.008))
    assert uniaxial_strength(40.0, 0.05, 0.008) == pytest.approx(1e5)
    with pytest.raises(UserError):
        brazilian_tensile_strength(10.0, 0.1, 0.0)

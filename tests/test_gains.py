"""cosim/gains.py's description of an analysis, on integer-order polynomials whose roots are known:
mu = 2 gives q = 1 and the polynomial (1 + alpha) sigma^2 + beta sigma + gamma."""

from cosim import gains


def test_a_stable_pair_of_complex_roots():
    # sigma^2 + 2 sigma + 5: sigma = -1 +- 2i, |arg| = 180 - atan(2) = 116.57 degrees, damping 1 / sqrt(5).
    assert gains.describe(0.0, 2.0, 5.0, 2.0).splitlines() == [
        "alpha = 0.0, beta = 2.0, gamma = 5.0, mu = 2.0",
        "commensurate order q = 1; polynomial in sigma = lambda^q, highest power first:",
        "  1 2 5",
        "roots sigma, |arg sigma| (stability needs > 90.0 deg):",
        "  -1.00000 +2.00000i    116.57 deg",
        "  -1.00000 -2.00000i    116.57 deg",
        "modes lambda = sigma^(1/q) on the principal sheet (decay rate, frequency):",
        "  -1.0000 +2.0000i   damping ratio 0.447",
        "Matignon verdict: STABLE (margin +26.57 deg)",
    ]


def test_an_unstable_pair_and_a_root_at_zero():
    unstable = gains.describe(0.0, -2.0, 5.0, 2.0).splitlines()
    assert unstable[-2:] == ["  +1.0000 +2.0000i   damping ratio -0.447", "Matignon verdict: UNSTABLE (margin -26.57 deg)"]
    # 2 sigma^2 + 2 sigma (alpha = 1 adds to sigma^2's 1): roots 0 and -1; a mode at 0 has damping 1 by convention.
    at_zero = gains.describe(1.0, 2.0, 0.0, 2.0).splitlines()
    assert at_zero[2] == "  2 2 0"
    assert at_zero[4] == "  +0.00000 +0.00000i      0.00 deg" and at_zero[5] == "  -1.00000 +0.00000i    180.00 deg"
    assert at_zero[7] == "  +0.0000 +0.0000i   damping ratio 1.000" and at_zero[-1] == "Matignon verdict: UNSTABLE (margin -90.00 deg)"
    assert len(at_zero) == 9, "sigma = -1 lies on the branch cut: no mode on the principal sheet"


def test_the_command_line_prints_the_description(capsys):
    gains.main(["--alpha", "0", "--beta", "2", "--gamma", "5", "--mu", "2"])
    assert capsys.readouterr().out == gains.describe(0.0, 2.0, 5.0, 2.0) + "\n"
    gains.main([])
    assert capsys.readouterr().out == gains.describe(40.0, 50.0, 60.0, 2.5) + "\n"


def test_modes_are_listed_fastest_growing_first_and_a_unit_mode_has_its_damping():
    # sigma^2 - 3 sigma + 2: sigma = 1 and 2, both on the principal sheet, both growing (damping -1).
    lines = gains.describe(0.0, -3.0, 2.0, 2.0).splitlines()
    assert lines[-3:] == ["  +2.0000 +0.0000i   damping ratio -1.000", "  +1.0000 +0.0000i   damping ratio -1.000",
                          "Matignon verdict: UNSTABLE (margin -90.00 deg)"]

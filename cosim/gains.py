"""Gain analysis of the linearised sliding-surface dynamics, with Matignon's stability criterion.

On s = 0 the error obeys  e' + alpha D^(mu-1) e + beta D^(mu-2) e + gamma I[e] = 0  (eq. 11 with
sig(e)^(r/m) taken as e, i.e. r/m = 1). In Laplace form, times lambda:
    lambda^2 + alpha lambda^mu + beta lambda^(mu-1) + gamma = 0.
With the commensurate order q (mu - 2 = p q, 1 = n q) and sigma = lambda^q this is a polynomial in sigma.
Matignon: the system is asymptotically stable iff every root satisfies |arg sigma| > q pi / 2. Roots with
|arg sigma| < q pi are on the principal sheet and give the modes lambda = sigma^(1/q).
"""

import argparse
import dataclasses
from fractions import Fraction

import numpy as np


@dataclasses.dataclass
class Analysis:
    q: float
    coefficients: list
    roots: np.ndarray
    stable: bool
    modes: list

    def margin_degrees(self):
        """min |arg sigma| - q 90 degrees: how far the closest root is from the stability boundary."""
        return float(np.min(np.abs(np.degrees(np.angle(self.roots))))) - self.q * 90.0


def commensurate_order(mu, max_denominator=100):
    fraction = Fraction(mu - 2.0).limit_denominator(max_denominator)
    if abs(float(fraction) - (mu - 2.0)) > 1e-12:
        raise ValueError(f"mu - 2 = {mu - 2.0} is not a fraction with denominator up to {max_denominator}")
    return Fraction(1, fraction.denominator)


def analyse(alpha, beta, gamma, mu):
    q = commensurate_order(mu)
    n = int(1 / q)
    powers = {2 * n: 1.0}
    for power, gain in ((int(mu * n), alpha), (int((mu - 1) * n), beta), (0, gamma)):
        powers[power] = powers.get(power, 0.0) + gain
    degree = max(powers)
    coefficients = [powers.get(degree - i, 0.0) for i in range(degree + 1)]
    roots = np.roots(coefficients)
    qf = float(q)
    stable = bool(np.all(np.abs(np.angle(roots)) > qf * np.pi / 2 + 1e-12))
    modes = [complex(r) ** (1 / qf) for r in roots if abs(np.angle(r)) < qf * np.pi]
    return Analysis(qf, coefficients, roots, stable, modes)


def describe(alpha, beta, gamma, mu):
    a = analyse(alpha, beta, gamma, mu)
    lines = [f"alpha = {alpha}, beta = {beta}, gamma = {gamma}, mu = {mu}",
             f"commensurate order q = {a.q:g}; polynomial in sigma = lambda^q, highest power first:",
             "  " + " ".join(f"{c:g}" for c in a.coefficients),
             "roots sigma, |arg sigma| (stability needs > {:.1f} deg):".format(a.q * 90)]
    for r in sorted(a.roots, key=lambda r: abs(np.angle(r))):
        lines.append(f"  {r.real:+.5f} {r.imag:+.5f}i   {abs(np.degrees(np.angle(r))):7.2f} deg")
    lines.append("modes lambda = sigma^(1/q) on the principal sheet (decay rate, frequency):")
    for m in sorted(a.modes, key=lambda m: -m.real):
        if m.imag >= 0:
            damping = -m.real / abs(m) if abs(m) > 0 else 1.0
            lines.append(f"  {m.real:+.4f} {m.imag:+.4f}i   damping ratio {damping:.3f}")
    lines.append(f"Matignon verdict: {'STABLE' if a.stable else 'UNSTABLE'} (margin {a.margin_degrees():+.2f} deg)")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0])
    parser.add_argument("--alpha", type=float, default=40.0)
    parser.add_argument("--beta", type=float, default=50.0)
    parser.add_argument("--gamma", type=float, default=60.0)
    parser.add_argument("--mu", type=float, default=2.5)
    args = parser.parse_args(argv)
    print(describe(args.alpha, args.beta, args.gamma, args.mu))


if __name__ == "__main__":
    main()

"""Independent reference values for tests/analytic.rs, computed with mpmath at 50 digits.

Solves m x'' + b x' + k x = 0 through the characteristic roots r = (-b +- sqrt(b^2 - 4km)) / 2m
(complex for the underdamped case), x = c1 e^{r1 t} + c2 e^{r2 t}, or (x0 + (v0 - r x0) t) e^{r t}
for the double root: a different formulation from the library's. Needs mpmath (pip install mpmath).
Run: python3 gen_oscillator_vectors.py
"""
import mpmath as mp

mp.mp.dps = 50

CASES = [
    # m, k, b, x0, v0, t
    (1, 4, 0.4, 1, 0, 1.0),
    (1, 4, 0.4, 1, 0, 10.0),
    (2, 3, 0.5, -0.5, 2, 3.7),
    (1, 1, 0, 1, 0, 2.5),
    (1, 1, 0, 0, 1, 100.0),
    (1, 4, 4, 1, 0, 1.0),     # critical: b^2 = 4km
    (2, 2, 4, 0.3, -1, 2.0),  # critical
    (1, 4, 10, 1, 0, 1.0),    # over
    (0.5, 1, 3, -1, 4, 5.0),  # over
    (1, 1, 2.0000001, 1, 0, 3.0),  # barely over
    (1, 1, 1.9999999, 1, 0, 3.0),  # barely under
    (1, 0, 1, 1, 2, 4.0),     # no spring: pure damping
    (3, 50, 1, 0.01, 0, 0.25),
]

def solve(m, k, b, x0, v0, t):
    m, k, b, x0, v0, t = map(mp.mpf, (m, k, b, x0, v0, t))
    disc = b * b - 4 * k * m
    if disc == 0:
        r = -b / (2 * m)
        x = (x0 + (v0 - r * x0) * t) * mp.e ** (r * t)
        v = (v0 - r * x0) * mp.e ** (r * t) + r * x
        return x, v
    sq = mp.sqrt(mp.mpc(disc))
    r1, r2 = (-b + sq) / (2 * m), (-b - sq) / (2 * m)
    c2 = (v0 - r1 * x0) / (r2 - r1)
    c1 = x0 - c2
    x = c1 * mp.e ** (r1 * t) + c2 * mp.e ** (r2 * t)
    v = c1 * r1 * mp.e ** (r1 * t) + c2 * r2 * mp.e ** (r2 * t)
    return mp.re(x), mp.re(v)

for case in CASES:
    x, v = solve(*case)
    m, k, b, x0, v0, t = case
    print(f"    ({float(m)!r}, {float(k)!r}, {float(b)!r}, {float(x0)!r}, {float(v0)!r}, {float(t)!r}, {mp.nstr(x, 20)}, {mp.nstr(v, 20)}),")

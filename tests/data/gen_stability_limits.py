"""Independent reference limits for tests/stability.rs: the true largest stable dt of every explicit
scheme on random linear networks with non-proportional damping, from eigenvalues (numpy), not
from the library's code.

Each network is 1D (zero-rest-length springs, anchors and drag are isotropic, so 2D and 3D
decouple into copies of it): 4-10 particles, one or two pinned, masses 0.5-3, springs between
random pairs (stiffness 1-100, damping 0-0.5 chosen independently of the stiffness), anchors
(stiffness 1-50, damping 0-2), drag 0-0.3. With f = -K x - C v, the first-order matrix over the
free particles is A = [[0, I], [-M^-1 K, -M^-1 C]].

- Runge-Kutta schemes (forward Euler, midpoint, Heun, RK4), whose step is R(h A) with R the
  stability polynomial: for every eigenvalue l of A, the largest h with |R(h l)| <= 1 (scanned
  up from 1e-5 in steps of 0.5 %, then bisected); the limit is the smallest over l. Forward Euler's
  is also min -2 Re(l) / |l|^2, checked.
- Symplectic Euler and velocity Verlet (the library's variant: the new acceleration at the
  Euler-predicted velocity v + h a), whose step is not a function of h A: the step matrix G(h)
  from M, K, C by the schemes' formulas, and the first h with spectral radius above 1 + 1e-12
  (same scan and bisection).

Values are written with 17 significant digits; inputs are multiples of 2^-10, exact in f64.
Run: python3 gen_stability_limits.py > stability_limits.txt
"""
import numpy as np

SEED = 20261216
COUNT = 12


def q(x):
    return round(x * 1024) / 1024


def network(rng):
    n = int(rng.integers(4, 11))
    pinned = int(rng.integers(1, 3))
    x = [q(rng.uniform(-2, 2)) for _ in range(n)]
    v = [q(rng.uniform(-1, 1)) for _ in range(n)]
    m = [0.0 if i < pinned else q(rng.uniform(0.5, 3)) for i in range(n)]
    springs = []
    for a in range(n):
        # a chain through every particle, plus a random extra spring
        for b in [(a + 1) % n, int(rng.integers(0, n))]:
            if a != b and (b, a) not in [(s[0], s[1]) for s in springs] and (a, b) not in [(s[0], s[1]) for s in springs]:
                springs.append((a, b, q(rng.uniform(1, 100)), q(rng.uniform(0, 0.5))))
    anchors = []
    for _ in range(2):
        i = int(rng.integers(pinned, n))
        anchors.append((i, q(rng.uniform(-1, 1)), q(rng.uniform(1, 50)), q(rng.uniform(0, 2))))
    drag = q(rng.uniform(0, 0.3))
    return x, v, m, springs, anchors, drag


def matrices(m, springs, anchors, drag):
    n = len(m)
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    for a, b, k, c in springs:
        for (i, j, s) in [(a, a, 1), (b, b, 1), (a, b, -1), (b, a, -1)]:
            K[i, j] += s * k
            C[i, j] += s * c
    for i, _, k, c in anchors:
        K[i, i] += k
        C[i, i] += c
    for i in range(n):
        C[i, i] += drag
    free = [i for i in range(n) if m[i] > 0]
    Mi = np.diag([1 / m[i] for i in free])
    K = K[np.ix_(free, free)]
    C = C[np.ix_(free, free)]
    return Mi, K, C


POLY = {
    "forward-euler": [1, 1],
    "midpoint": [1, 1, 1 / 2],
    "heun": [1, 1, 1 / 2],
    "rk4": [1, 1, 1 / 2, 1 / 6, 1 / 24],
}


def first_unstable(stable, start):
    """Largest h with stable(h), scanning up from `start` by 0.5 % then bisecting."""
    lo = start
    assert stable(lo)
    hi = lo * 1.005
    while stable(hi):
        lo, hi = hi, hi * 1.005
        if hi > 1e4:
            return float("inf")
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if stable(mid):
            lo = mid
        else:
            hi = mid
    return lo


def limits(m, springs, anchors, drag):
    Mi, K, C = matrices(m, springs, anchors, drag)
    f = len(Mi)
    I = np.eye(f)
    A = np.block([[np.zeros((f, f)), I], [-Mi @ K, -Mi @ C]])
    lam = np.linalg.eigvals(A)
    out = {}
    fe = min(-2 * l.real / abs(l) ** 2 for l in lam if abs(l) > 1e-12)
    start = 1e-5
    for name, p in POLY.items():
        def stable(h, p=p):
            return bool(np.all(np.abs(np.polyval(p[::-1], h * lam)) <= 1))
        out[name] = first_unstable(stable, start)
    assert abs(out["forward-euler"] - fe) < 1e-9 * fe, (out["forward-euler"], fe)

    def se(h):
        V = I - h * Mi @ C
        return np.block([[I - h * h * Mi @ K, h * V], [-h * Mi @ K, V]])

    def vv(h):
        # a0 = Mi (-K x - C v); x' = x + h v + h^2/2 a0; vp = v + h a0; a1 = Mi (-K x' - C vp);
        # v' = v + h/2 (a0 + a1)
        a0 = np.hstack([-Mi @ K, -Mi @ C])
        xn = np.hstack([I, h * I]) + 0.5 * h * h * a0
        vp = np.hstack([np.zeros((f, f)), I]) + h * a0
        a1 = -Mi @ K @ xn - Mi @ C @ vp
        vn = np.hstack([np.zeros((f, f)), I]) + 0.5 * h * (a0 + a1)
        return np.vstack([xn, vn])

    for name, G in [("symplectic-euler", se), ("velocity-verlet", vv)]:
        def stable(h, G=G):
            return max(abs(np.linalg.eigvals(G(h)))) <= 1 + 1e-12
        out[name] = first_unstable(stable, start)
    return out


def main():
    rng = np.random.default_rng(SEED)
    print(f"# generated by gen_stability_limits.py (seed {SEED}); see its docstring")
    for _ in range(COUNT):
        x, v, m, springs, anchors, drag = network(rng)
        lim = limits(m, springs, anchors, drag)
        print("network " + " ".join(f"{k}={lim[k]:.17g}" for k in sorted(lim)))
        for xi, vi, mi in zip(x, v, m):
            print(f"particle {xi!r} {vi!r} {mi!r}")
        for a, b, k, c in springs:
            print(f"spring {a} {b} {k!r} {c!r}")
        for i, p, k, c in anchors:
            print(f"anchor {i} {p!r} {k!r} {c!r}")
        print(f"drag {drag!r}")
        print("end")


if __name__ == "__main__":
    main()

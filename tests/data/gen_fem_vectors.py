"""Independent reference forces and energies for tests/suite/fem.rs: the finite elements of the
four models written from their formulas with numpy (its SVD, determinant, inverse and log), not
from the library's code.

Cases: a 2D sheet of 2 x 2 cells (9 nodes, 8 triangles in the seed repository's order, rest
spacing 0.5) and the 6-tetrahedron unit cube (8 nodes), each deformed by a random map plus
random node offsets, with random velocities; every model, with and without Rayleigh damping;
and four damped states where the stvk and neohookean stiffness is indefinite (see main).
For an element with nodes n0..nd: Dm has the columns X_k - X_0, W = det(Dm) / d!, F = Ds Dm^-1,
H = -W P Dm^-T, node k gets column k - 1 of H and node 0 minus their sum. Rayleigh damping adds
gamma dP(F; Fdot) to P, Fdot = Ds(v) Dm^-1, with dP the models' differentials:
- linear: P = 2 mu e + lambda tr(e) I, e = sym(F) - I; dP = 2 mu sym(dF) + lambda tr(dF) I.
- stvk: P = F S, S = 2 mu E + lambda tr(E) I, E = (F^T F - I)/2; dP its derivative made
  positive semi-definite in the frame of the signed SVD (see definite_differential), from the
  energy as a function of the singular values.
- corotated: F = U diag(s) V^T with det U = det V = 1 (a reflection in the last s),
  P = U diag(2 mu (s - 1) + lambda sum(s - 1)) V^T; dP = U dP^ V^T, G = U^T dF V,
  dP^_ii = 2 mu G_ii + lambda tr(G), and for i != j: mu (G_ij + G_ji)
  + t (G_ij - G_ji) / 2 with t = max(p_i + p_j, 0) / max(s_i + s_j, 1e-4) (the library's
  documented definite form; exact where the clamps are inactive).
- neohookean: P = mu (F - F^-T) + lambda ln(J) F^-T; dP as for stvk.
Energies: W psi summed (linear mu e:e + lambda tr(e)^2 / 2; stvk the same of E; corotated
mu sum (s - 1)^2 + lambda (sum (s - 1))^2 / 2; neohookean mu (F:F - d)/2 - mu ln J +
lambda (ln J)^2 / 2).

Inputs are multiples of 2^-10, exact in f64; outputs have 17 significant digits.
Run: python3 gen_fem_vectors.py > fem_vectors.txt
"""
import numpy as np

SEED = 20261217


def q(x):
    return np.round(np.asarray(x) * 1024) / 1024


def sheet():
    n = 2
    rest = np.array([[i * 0.5, j * 0.5] for i in range(n + 1) for j in range(n + 1)])
    ident = lambda i, j: i * (n + 1) + j
    tris = []
    for i in range(n):
        for j in range(n):
            tris.append([ident(i, j), ident(i + 1, j), ident(i + 1, j + 1)])
            tris.append([ident(i, j), ident(i + 1, j + 1), ident(i, j + 1)])
    return rest, tris


def cube():
    rest = np.array([[i >> 2, (i >> 1) & 1, i & 1] for i in range(8)], dtype=float)
    c000, c001, c010, c011, c100, c101, c110, c111 = range(8)
    tets = [
        [c000, c100, c110, c111],
        [c000, c100, c111, c101],
        [c000, c101, c111, c001],
        [c000, c111, c011, c001],
        [c000, c111, c010, c011],
        [c000, c110, c010, c111],
    ]
    return rest, tets


def sym(a):
    return (a + a.T) / 2


def signed_svd(f):
    u, s, vt = np.linalg.svd(f)
    v = vt.T
    if np.linalg.det(u) < 0:
        u[:, -1] *= -1
        s[-1] *= -1
    if np.linalg.det(v) < 0:
        v[:, -1] *= -1
        s[-1] *= -1
    return u, s, v


def stress(model, mu, lam, f):
    d = f.shape[0]
    i = np.eye(d)
    if model == "linear":
        e = sym(f) - i
        return 2 * mu * e + lam * np.trace(e) * i
    if model == "stvk":
        e = (f.T @ f - i) / 2
        return f @ (2 * mu * e + lam * np.trace(e) * i)
    if model == "corotated":
        u, s, v = signed_svd(f)
        p = 2 * mu * (s - 1) + lam * np.sum(s - 1)
        return u @ np.diag(p) @ v.T
    inv_t = np.linalg.inv(f).T
    return mu * (f - inv_t) + lam * np.log(np.linalg.det(f)) * inv_t


CLAMPED = {"pairs": 0, "blocks": 0}


def principal(model, mu, lam, f, s):
    """p = d psi / d s and A = d p / d s of the stvk and neohookean energies as functions of
    the signed singular values s (J = prod(s))."""
    d = len(s)
    if model == "stvk":
        e = (s * s - 1) / 2
        p = s * (2 * mu * e + lam * np.sum(e))
        a = np.diag(2 * mu * e + lam * np.sum(e) + 2 * mu * s * s) + lam * np.outer(s, s)
        return p, a
    ln_j = np.log(np.prod(s))
    p = mu * s - mu / s + lam * ln_j / s
    a = np.diag(mu + (mu - lam * ln_j) / s**2) + lam * np.outer(1 / s, 1 / s)
    return p, a


def definite_differential(model, mu, lam, f, df):
    """The positive semi-definite differential of an isotropic model in the frame of the signed
    SVD: dP^ diagonal = A+ diag(G) (A+ keeps A's non-negative eigenvalues), and per pair i < j
    the symmetric part of (G_ij, G_ji) times max((p_i - p_j)/(s_i - s_j), 0), the
    antisymmetric part times max((p_i + p_j)/(s_i + s_j), 0)."""
    d = f.shape[0]
    u, s, v = signed_svd(f)
    p, a = principal(model, mu, lam, f, s)
    w, q = np.linalg.eigh(a)
    CLAMPED["blocks"] += int(np.any(w < 0))
    a_plus = q @ np.diag(np.maximum(w, 0)) @ q.T
    g = u.T @ df @ v
    dp = np.diag(a_plus @ np.diag(g))
    for i in range(d):
        for j in range(i + 1, d):
            if abs(s[i] - s[j]) > 1e-7:
                alpha = (p[i] - p[j]) / (s[i] - s[j])
            else:  # the limit, from the two models' closed forms
                alpha = (
                    mu * (3 * s[i] ** 2 - 1) + lam * np.sum(s * s - 1) / 2
                    if model == "stvk"
                    else mu + (mu - lam * np.log(np.prod(s))) / s[i] ** 2
                )
            beta = (p[i] + p[j]) / (s[i] + s[j])
            CLAMPED["pairs"] += int(alpha < 0) + int(beta < 0)
            alpha, beta = max(alpha, 0.0), max(beta, 0.0)
            sym, anti = (g[i, j] + g[j, i]) / 2, (g[i, j] - g[j, i]) / 2
            dp[i, j] = alpha * sym + beta * anti
            dp[j, i] = alpha * sym - beta * anti
    return u @ dp @ v.T


def differential(model, mu, lam, f, df):
    d = f.shape[0]
    i = np.eye(d)
    if model == "linear":
        return 2 * mu * sym(df) + lam * np.trace(df) * i
    if model in ("stvk", "neohookean"):
        return definite_differential(model, mu, lam, f, df)
    u, s, v = signed_svd(f)
    p = 2 * mu * (s - 1) + lam * np.sum(s - 1)
    g = u.T @ df @ v
    dp = np.zeros((d, d))
    for a in range(d):
        for b in range(d):
            if a == b:
                dp[a, b] = 2 * mu * g[a, a] + lam * np.trace(g)
            else:
                t = max(p[a] + p[b], 0.0) / max(s[a] + s[b], 1e-4)
                dp[a, b] = mu * (g[a, b] + g[b, a]) + t * (g[a, b] - g[b, a]) / 2
    return u @ dp @ v.T


def energy_density(model, mu, lam, f):
    d = f.shape[0]
    i = np.eye(d)
    if model in ("linear", "stvk"):
        e = sym(f) - i if model == "linear" else (f.T @ f - i) / 2
        return mu * np.sum(e * e) + lam * np.trace(e) ** 2 / 2
    if model == "corotated":
        _, s, _ = signed_svd(f)
        return mu * np.sum((s - 1) ** 2) + lam * np.sum(s - 1) ** 2 / 2
    ln_j = np.log(np.linalg.det(f))
    return mu * (np.sum(f * f) - d) / 2 - mu * ln_j + lam * ln_j**2 / 2


def evaluate(model, mu, lam, gamma, rest, elements, x, v):
    d = rest.shape[1]
    force = np.zeros_like(x)
    energy = 0.0
    for nodes in elements:
        dm = np.column_stack([rest[n] - rest[nodes[0]] for n in nodes[1:]])
        w = np.linalg.det(dm) / (2 if d == 2 else 6)
        dm_inv = np.linalg.inv(dm)
        f = np.column_stack([x[n] - x[nodes[0]] for n in nodes[1:]]) @ dm_inv
        fdot = np.column_stack([v[n] - v[nodes[0]] for n in nodes[1:]]) @ dm_inv
        p = stress(model, mu, lam, f) + gamma * differential(model, mu, lam, f, fdot)
        h = -w * p @ dm_inv.T
        for k, n in enumerate(nodes[1:]):
            force[n] += h[:, k]
        force[nodes[0]] -= h.sum(axis=1)
        energy += w * energy_density(model, mu, lam, f)
    return force, energy


def main():
    rng = np.random.default_rng(SEED)
    print(f"# generated by gen_fem_vectors.py (seed {SEED}); see its docstring")
    for rest, elements in (sheet(), cube()):
        d = rest.shape[1]
        for model in ("linear", "stvk", "corotated", "neohookean"):
            for gamma in (0.0, 0.25):
                a = q(np.eye(d) + rng.uniform(-0.15, 0.15, (d, d)))
                x = q(rest @ a.T + rng.uniform(-0.04, 0.04, rest.shape))
                v = q(rng.uniform(-1, 1, rest.shape))
                mu, lam = q(rng.uniform(0.5, 2)), q(rng.uniform(0, 4))
                write(model, mu, lam, gamma, rest, elements, x, v)
    # Damped states where the exact stvk and neohookean stiffness is indefinite, so that the
    # definite differential clamps its diagonal block A: stvk compressed to 0.7, neohookean
    # expanded (1.6 in 2D, 1.4 in 3D), mu = 1, lambda = 4.
    rng = np.random.default_rng(SEED + 1)
    for rest, elements in (sheet(), cube()):
        d = rest.shape[1]
        for model, scale in (("stvk", 0.7), ("neohookean", 1.6 if d == 2 else 1.4)):
            a = q(scale * np.eye(d) + rng.uniform(-0.05, 0.05, (d, d)))
            x = q(rest @ a.T + rng.uniform(-0.02, 0.02, rest.shape))
            v = q(rng.uniform(-1, 1, rest.shape))
            before = CLAMPED["blocks"]
            write(model, 1.0, 4.0, 0.25, rest, elements, x, v)
            assert CLAMPED["blocks"] > before


def write(model, mu, lam, gamma, rest, elements, x, v):
    d = rest.shape[1]
    force, energy = evaluate(model, mu, lam, gamma, rest, elements, x, v)
    print(f"case {model} {d} {float(mu)!r} {float(lam)!r} {float(gamma)!r}")
    for r, xi, vi in zip(rest, x, v):
        print("node", " ".join(repr(float(c)) for c in (*r, *xi, *vi)))
    for e in elements:
        print("element", " ".join(str(n) for n in e))
    for fi in force:
        print("force", " ".join(f"{c:.17g}" for c in fi))
    print(f"energy {energy:.17g}")


main()
import sys
print(f"clamped: {CLAMPED}", file=sys.stderr)

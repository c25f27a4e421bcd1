"""Plain-Python loop versions of CHER selection and HEREBP energy, straight from docs/algorithm.md.

They are the test oracles (tests/test_selection_*.py import this module) and the
"as the authors coded it" side of bench/selection.py: loops over candidates and
graph nodes, one worker at a time, like the reference's ``fa``/``lazier_greedy_fa``.
Never imported by the package.

Randomness: the greedy consumes the same uniforms as the kernel
(``cher_sweep.learner.selection.cher.greedy_uniforms``), one row of m per random step, turned
into positions of the remaining list by the same rule, written here as a loop.
"""

from __future__ import annotations

import math

import numpy as np


def dist(a, b) -> float:
    """Euclidean distance, summing squares dimension by dimension (B3)."""
    s = 0.0
    for x, y in zip(a, b):
        s += (x - y) ** 2
    return math.sqrt(s)


def loop_graph(X, K: int, self_similarity: bool, kdtree: bool = False):
    """Per node j: its coverers and their sims, as lists; plus σ.

    cover[j] = K nearest others of j (ties → lower index), then j itself if
    self_similarity; sim = exp(−d²/σ²) with σ = mean 1-NN distance (B3, Eq. 1);
    σ = 0 → sim = [d == 0]. kdtree=True finds the neighbours with scipy's kd-tree, like
    the authors' sklearn kd-tree (used by the bench; the oracle uses the brute loop).
    """
    C = len(X)
    nbrs, dists = [], []
    if kdtree:
        from scipy.spatial import cKDTree

        dd, ii = cKDTree(np.asarray(X)).query(np.asarray(X), k=K + 1)
        for j in range(C):
            pairs = [(float(d), int(i)) for d, i in zip(dd[j], ii[j]) if int(i) != j][:K]
            nbrs.append([i for _, i in pairs])
            dists.append([d for d, _ in pairs])
    else:
        for j in range(C):
            pairs = sorted((dist(X[j], X[i]), i) for i in range(C) if i != j)[:K]
            nbrs.append([i for _, i in pairs])
            dists.append([d for d, _ in pairs])
    sigma = sum(d[0] for d in dists) / C
    cover, sims = [], []
    for j in range(C):
        s = [_rbf(d, sigma) for d in dists[j]]
        c = list(nbrs[j])
        if self_similarity:
            c.append(j)
            s.append(1.0)
        cover.append(c)
        sims.append(s)
    return cover, sims, sigma


def _rbf(d: float, sigma: float) -> float:
    if sigma > 0:
        return math.exp(-(d ** 2) / (sigma ** 2))
    return 1.0 if d == 0 else 0.0


def loop_positions(u_row, n: int) -> list[int]:
    """m distinct positions of [0, n) from m uniforms: draw q is the ⌊u_q(n−q)⌋-th free one."""
    chosen: list[int] = []
    for q, uq in enumerate(u_row):
        x = min(int(uq * (n - q)), n - q - 1)
        for s in sorted(chosen):
            if x >= s:
                x += 1
        chosen.append(x)
    return chosen


def loop_gain(c: int, cov, cover, sims):
    """Σ_j max(0, sim(c, j) − cov_j) over all nodes j that c covers, and the updated cov."""
    gain = 0.0
    new_cov = list(cov)
    for j in range(len(cover)):  # every node, like the reference's ``for i in v_set``
        for e in range(len(cover[j])):
            if cover[j][e] == c:
                s = sims[j][e]
                gain += max(0.0, s - cov[j])
                if s > new_cov[j]:
                    new_cov[j] = s
    return gain, new_cov


def loop_select(X, Y, D, u, *, k: int, m: int, lam: float, graph_k: int = 1, self_similarity: bool = False,
                proximity: str = "distance_penalty", coverage_quirk: bool = True, kdtree: bool = False) -> list[int]:
    """One worker's CHER selection (B3; Alg. 1). X, Y, D: (C, d); u: (S, m) uniforms."""
    X, Y, D = [list(map(float, r)) for r in X], [list(map(float, r)) for r in Y], [list(map(float, r)) for r in D]
    C = len(X)
    cover, sims, sigma = loop_graph(X, graph_k, self_similarity, kdtree)
    if proximity == "distance_penalty":
        signed = [-dist(X[c], Y[c]) for c in range(C)]
    else:
        signed = [_rbf(dist(X[c], D[c]), sigma) for c in range(C)]
    if math.isinf(lam):
        return sorted(range(C), key=lambda c: (-signed[c], c))[:k]
    rem = list(range(C))
    cov = [0.0] * C
    A: list[int] = []
    for i in range(k):
        n = C - i
        pos = loop_positions(u[i], n) if n > m else list(range(n))
        best, win, win_cov = -math.inf, None, None
        for q, p in enumerate(pos):
            c = rem[p]
            gain, new_cov = loop_gain(c, cov, cover, sims)
            score = gain + lam * signed[c]
            if score > best:
                best, win, win_cov = score, q, new_cov
                if coverage_quirk:
                    cov = new_cov  # B3 step 3: later draws are scored against this
        if not coverage_quirk:
            cov = win_cov
        p = pos[win]
        A.append(rem[p])
        rem[p] = rem[n - 1]
        rem.pop()
    return A


def loop_fl(selected, cover, sims) -> float:
    """F_div(A) = Σ_j max_{i ∈ A ∩ cover(j)} sim_ij."""
    A = set(selected)
    total = 0.0
    for j in range(len(cover)):
        best = 0.0
        for c, s in zip(cover[j], sims[j]):
            if c in A and s > best:
                best = s
        total += best
    return total


# ---- HEREBP (C2) ----------------------------------------------------------------------

def loop_energy(ag, *, rotational: bool, w_potential=1.0, w_linear=1.0, w_rotational=1.0, clip_energy=999.0,
                legacy_euler: bool = True, dt: float = 0.04, g: float = 9.81, mass: float = 1.0,
                inertia: float = 1.0) -> float:
    """Trajectory energy of one episode's achieved goals ag (T+1, dg), step by step (C2)."""
    T = len(ag) - 1
    p = [list(map(float, a[:3])) for a in ag]
    phi = []
    if rotational:
        for a in ag:
            w, x, y, z = map(float, a[3:7])
            roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
            pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
            yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
            phi.append([roll, pitch, yaw])
        if not legacy_euler:
            for d in range(3):  # unwrap: add ±2π whenever a step jumps by more than π
                off = 0.0
                prev_raw = phi[0][d]
                for t in range(1, T + 1):
                    raw = phi[t][d]
                    step = raw - prev_raw
                    if step > math.pi:
                        off -= 2 * math.pi
                    elif step < -math.pi:
                        off += 2 * math.pi
                    prev_raw = raw
                    phi[t][d] = raw + off
    E = []
    for t in range(1, T + 1):
        U = g * mass * (p[t][2] - p[0][2])
        K = 0.5 * mass * sum(((p[t][d] - p[t - 1][d]) / dt) ** 2 for d in range(3))
        R = 0.5 * inertia * sum(((phi[t][d] - phi[t - 1][d]) / dt) ** 2 for d in range(3)) if rotational else 0.0
        E.append(w_potential * U + w_linear * K + w_rotational * R)
    e = 0.0
    for t in range(T):
        dE = E[t] if t == 0 else E[t] - E[t - 1]
        e += min(max(dE, 0.0), clip_energy)
    return e


# ---- the authors' structure (bench side (a)) ------------------------------------------

def authors_fa(k, a_set, v_set, sim, col):
    """The reference's ``fa``: marginal facility-location gain of k and the updated coverage,
    scanning every node (v_set) and building a new coverage list each time."""
    if len(a_set) == 0:
        init_a_set = []
        marginal_v = 0
        for i in v_set:
            max_ki = 0
            if k == col[i]:
                max_ki = sim[i]
            init_a_set.append(max_ki)
            marginal_v += max_ki
        return marginal_v, init_a_set
    new_a_set = []
    marginal_v = 0
    for i in v_set:
        sim_ik = 0
        if k == col[i]:
            sim_ik = sim[i]
        if sim_ik > a_set[i]:
            max_ki = sim_ik
            new_a_set.append(max_ki)
            marginal_v += max_ki - a_set[i]
        else:
            new_a_set.append(a_set[i])
    return marginal_v, new_a_set


def authors_loop_select(goals, ac_goals, u, *, k: int, m: int, lam: float, numpy_scalars: bool = True) -> list[int]:
    """One worker's selection the way the reference's ``lazier_and_goals_sample_kg`` does it (B3).

    goals, ac_goals: (C, d) numpy arrays (already sliced); u: (S, m) uniforms. The
    1-NN graph comes from a kd-tree (scipy's here, sklearn's there), ‖g − ag‖ is a
    numpy norm per evaluation, the gain is the full-scan ``fa`` over numpy arrays
    ``col`` and ``sim`` as in the reference (the COO arrays of ``kneighbors_graph``), so
    every ``col[i]``/``sim[i]`` is a numpy scalar; ``numpy_scalars=False`` converts them
    to Python lists first (a faster loop than the reference's). Two changes, both to
    share the kernel's random draws: the m-subset comes from ``loop_positions`` instead
    of ``random.sample``, and the winner leaves the remaining list by swap-with-last
    instead of ``list.remove``.
    """
    from scipy.spatial import cKDTree

    C = len(goals)
    dd, ii = cKDTree(goals).query(goals, k=2)
    col, data = [], []
    for j in range(C):  # the nearest other (self is first unless duplicated)
        nb = int(ii[j, 0]) if int(ii[j, 0]) != j else int(ii[j, 1])
        col.append(nb)
        data.append(float(dd[j, 1]) if int(ii[j, 0]) == j else float(dd[j, 0]))
    data = np.asarray(data)
    sigma = np.mean(data)
    sim = np.exp(-np.divide(np.power(data, 2), sigma ** 2)) if sigma > 0 else (data == 0).astype(float)
    col = np.asarray(col, np.int32)
    if not numpy_scalars:
        sim, col = [float(x) for x in sim], [int(x) for x in col]
    idx_set = list(range(C))
    v_set = list(range(C))
    max_set: list = []
    sel_idx_set = []
    for i in range(k):
        n = C - i
        pos = loop_positions(u[i], n) if n > m else list(range(n))
        sub_set = [idx_set[p] for p in pos]
        sel_q = -1
        max_marginal = float("-inf")
        for j in range(len(sub_set)):
            k_idx = sub_set[j]
            marginal_v, new_a_set = authors_fa(k_idx, max_set, v_set, sim, col)
            euc = np.linalg.norm(goals[k_idx] - ac_goals[k_idx])
            marginal_v = marginal_v - lam * euc
            if marginal_v > max_marginal:
                sel_q = j
                max_marginal = marginal_v
                max_set = new_a_set  # the coverage quirk (B3 step 3)
        p = pos[sel_q]
        sel_idx_set.append(idx_set[p])
        idx_set[p] = idx_set[n - 1]
        idx_set.pop()
    return sel_idx_set

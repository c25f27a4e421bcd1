"""CHER: curriculum-guided hindsight selection (docs/algorithm.md B2–B5; paper Eq. 1–7, Alg. 1).

Per call and virtual worker w, C relabelled candidates (B2 step 1) are reduced to k
selected ones by stochastic greedy maximisation of

    F(A) = λ·F_prox(A) + F_div(A)                                   (Eq. 3)

over a sparse nearest-neighbour graph of the relabelled goals X (B3). Every switch
where the authors' code and the paper differ is a separate argument (B5):

=================  ===========================  ==============================
switch             ``authors`` (code, default)  ``paper`` (Eq. 1–7, Alg. 1)
=================  ===========================  ==============================
graph_k            1                            ⌈log2 C⌉
self_similarity    False                        True
proximity          distance_penalty −λ‖X−Y‖     rbf_to_desired +λ·sim(X, D)
proximity_bandw.   graph (σ of the kNN graph)   to_desired (mean ‖X − D‖)
relabel_all        False (future_p = 0.8)       True (Alg. 2: the whole pool)
coverage_quirk     True (B3 step 3)             False (clean stochastic greedy)
=================  ===========================  ==============================

Graph convention (both variants). Node j is *covered* by its K nearest other
candidates N_K(j) (Euclidean on X, self excluded; see ``knn`` for ties) and, with
``self_similarity``, by itself (sim_jj = 1). i covers j with sim_ij = exp(−d_ij²/σ²)
(Eq. 1) and F_div(A) = Σ_j max_{i ∈ A ∩ cover(j)} sim_ij (Eq. 5 on the sparse graph,
Wei et al. 2014; 0 if no coverer of j is in A). With K = 1 and no self-similarity this
is exactly the authors' directed 1-NN graph: k gains only from the j with nn(j) = k.
σ is the mean 1-NN distance for every K (B5.4; the paper leaves σ open).

Random draws. Step i of the greedy takes an ordered, uniformly random m-subset of the
C − i remaining candidates. It is generated from uniforms u (S, W, m) drawn up front
(``greedy_uniforms``) by ``draw_positions``, so a plain-loop oracle can consume the very
same draws. Steps with m ≥ C − i take all remaining candidates (exact greedy).

Compiled code. The greedy (k dependent steps) and ``draw_positions`` are numba
``@njit(cache=True)`` functions, and so is the all-pairs kNN scan up to DENSE_MAX_CANDIDATES
(scipy's kd-tree above). The first call on a machine compiles them: measured 5–7 s
on a busy 2-core box (numba's own import adds ~0.3 s to importing this module). The
machine code is cached in this package's ``__pycache__``; a later process loads it in
~0.2–0.3 s, so the compile is paid once per machine (and again after this file changes).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from ... import metrics as M
from ...config import CherConfig
from .base import Candidates, Selector

# Up to this many candidates the kNN graph comes from a compiled scan over all pairs;
# above it from one kd-tree per worker (C² work per worker would dominate at C = 8192).
DENSE_MAX_CANDIDATES = 512
ROTATION = slice(3, 7)  # the object quaternion (w, x, y, z) of the hand-manipulation goals (B3)


# --------------------------------------------------------------------------------------
# graph


@dataclass(frozen=True)
class Graph:
    """Sparse coverage graph of W independent candidate sets.

    cover: (W, C, E) int   candidates covering node j (E = K, or K + 1 with self last)
    sim:   (W, C, E)       sim(cover[w, j, e], j) (Eq. 1)
    sigma: (W,)            RBF bandwidth = mean 1-NN distance (B3)
    """

    cover: np.ndarray
    sim: np.ndarray
    sigma: np.ndarray


def _sqdist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Σ_d (a − b)², summed dimension by dimension in order.

    Elementwise rather than the Gram identity |a|² + |b|² − 2a·b, so duplicates are
    exactly 0 and distances are bitwise those of a per-pair loop over dimensions.
    """
    out = np.square(a[..., 0] - b[..., 0])
    for d in range(1, a.shape[-1]):
        out += np.square(a[..., d] - b[..., d])
    return out


@njit(cache=True)
def _knn_scan(X: np.ndarray, K: int) -> tuple[np.ndarray, np.ndarray]:
    """Dense path of ``knn``: every pair, per worker; exact (distance, index) order."""
    W, C, d = X.shape
    idx = np.empty((W, C, K), np.int64)
    dist = np.empty((W, C, K))
    XT = np.empty((d, C))
    s = np.empty(C)
    bs = np.empty(K)
    for w in range(W):
        for t in range(d):
            for i in range(C):
                XT[t, i] = X[w, i, t]
        for j in range(C):
            # squared distances of j to every i, dimension by dimension (as ``_sqdist``)
            for i in range(C):
                s[i] = (XT[0, j] - XT[0, i]) ** 2
            for t in range(1, d):
                for i in range(C):
                    s[i] += (XT[t, j] - XT[t, i]) ** 2
            s[j] = np.inf  # self excluded (B3)
            bd, bi = dist[w, j], idx[w, j]
            bd[:] = np.inf
            bs[:] = np.inf
            for i in range(C):
                if s[i] > bs[K - 1]:
                    continue  # sqrt is monotone: cannot beat the K-th best
                r = np.sqrt(s[i])
                if r < bd[K - 1]:  # strict: an equal distance keeps the lower index (i ascends)
                    p = K - 1
                    while p > 0 and bd[p - 1] > r:
                        bd[p], bs[p], bi[p] = bd[p - 1], bs[p - 1], bi[p - 1]
                        p -= 1
                    bd[p], bs[p], bi[p] = r, s[i], i
    return idx, dist


def knn(X: np.ndarray, K: int) -> tuple[np.ndarray, np.ndarray]:
    """K nearest *other* candidates of every candidate, per worker.

    X: (W, C, d). Returns idx (W, C, K) int in ascending distance and dist (W, C, K)
    (exact Euclidean distances of the chosen pairs).

    Dense path (C ≤ DENSE_MAX_CANDIDATES): a compiled scan over all pairs (``_knn_scan``)
    with the per-pair distances of ``_sqdist``; order is by (distance, index) exactly,
    as in a per-pair loop. kd-tree path above that: for K = 1 the neighbour is the lower
    index among exact duplicates (``_lowest_duplicate``); for K > 1 a tie at the K-th
    distance may keep a different member of the tie.
    """
    W, C, _ = X.shape
    if not 1 <= K < C:
        raise ValueError(f"cher.graph_k: need 1 ≤ K < |B| = {C} (K other candidates per node), got {K}")
    if C <= DENSE_MAX_CANDIDATES:
        return _knn_scan(np.ascontiguousarray(X, np.float64), K)
    idx = np.empty((W, C, K), np.int64)
    rows = np.arange(C)[:, None]
    for w in range(W):  # one tree per worker; C log C work each, no per-candidate loop
        _, nb = cKDTree(X[w]).query(X[w], k=K + 1)
        nb = nb.reshape(C, K + 1)
        # Self is usually first, but not among exact duplicates: drop it wherever it is,
        # else the farthest (then all K + 1 were at distance 0).
        is_self = nb == rows
        is_self[:, -1] |= ~is_self.any(1)
        idx[w] = nb[~is_self].reshape(C, K)
    w_ix = np.arange(W)[:, None, None]
    dist = np.sqrt(_sqdist(X[:, :, None, :], X[w_ix, idx]))
    if K == 1:
        if (dist == 0).any():
            idx = _lowest_duplicate(X, idx)
    else:
        order = np.lexsort((idx, dist), axis=-1)  # ascending exact distance, then index
        idx = np.take_along_axis(idx, order, -1)
        dist = np.take_along_axis(dist, order, -1)
    return idx, dist


def _lowest_duplicate(X: np.ndarray, nn: np.ndarray) -> np.ndarray:
    """Make 1-NN ties among exact duplicates go to the lowest index, as a per-pair scan would.

    X (W, C, d), nn (W, C, 1) from any ranking. A node with a duplicate of itself gets
    its lowest-index other duplicate (distance 0); any other node keeps its neighbour's
    point but the lowest index holding that point. Only runs when some distance is 0.
    """
    W, C, d = X.shape
    flat = X.reshape(W * C, d)
    wid = np.repeat(np.arange(W), C)
    order = np.lexsort(tuple(flat[:, j] for j in range(d - 1, -1, -1)) + (wid,))  # stable: equal rows by index
    xs = flat[order]
    new = np.ones(W * C, bool)
    new[1:] = (xs[1:] != xs[:-1]).any(1) | (wid[order][1:] != wid[order][:-1])
    gid_sorted = np.cumsum(new) - 1
    gid = np.empty(W * C, np.int64)
    gid[order] = gid_sorted
    first = order[new]  # lowest flat index of every group
    size = np.bincount(gid_sorted)
    second = np.full(first.size, -1)
    has2 = size >= 2
    second[has2] = order[np.flatnonzero(new)[has2] + 1]
    r = np.arange(W * C)
    g = gid[r]
    nn_flat = nn[..., 0].ravel() + wid * C
    out = np.where(size[g] >= 2, np.where(first[g] == r, second[g], first[g]), first[gid[nn_flat]])
    return (out - wid * C).reshape(W, C, 1)


def rbf(d: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """exp(−d²/σ²) (Eq. 1); d (W, ...) and σ (W,).

    σ = 0 means every candidate has an exact duplicate (all 1-NN distances 0), where the
    reference would compute 0/0 = NaN. We take the limit σ → 0⁺ instead: sim = 1 for
    d = 0 and 0 otherwise, so duplicates still cover each other.
    """
    s = sigma.reshape((-1,) + (1,) * (d.ndim - 1))
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.exp(-np.square(d) / np.square(s))
    return np.where(s > 0, out, (d == 0).astype(np.float64))


def build_graph(X: np.ndarray, K: int = 1, self_similarity: bool = False) -> Graph:
    """Coverage graph over relabelled goals X (W, C, d) (B3 / Eq. 5; see module docstring)."""
    W, C, _ = X.shape
    idx, dist = knn(X, K)
    sigma = dist[:, :, 0].mean(1)  # mean 1-NN distance, recomputed per call (B3)
    sim = rbf(dist, sigma)
    if self_similarity:
        idx = np.concatenate([idx, np.broadcast_to(np.arange(C)[None, :, None], (W, C, 1))], -1)
        sim = np.concatenate([sim, np.ones((W, C, 1))], -1)
    return Graph(cover=idx, sim=sim, sigma=sigma)


def facility_location(graph: Graph, selected: np.ndarray) -> np.ndarray:
    """F_div(A) = Σ_j max_{i ∈ A ∩ cover(j)} sim_ij (Eq. 5 on the sparse graph).

    selected: (W, C) bool mask of A. Returns (W,).
    """
    w = np.arange(selected.shape[0])[:, None, None]
    hit = selected[w, graph.cover]  # (W, C, E)
    return np.where(hit, graph.sim, 0.0).max(-1).sum(-1)


# --------------------------------------------------------------------------------------
# proximity


def proximity(X: np.ndarray, Y: np.ndarray, D: np.ndarray, sigma: np.ndarray, mode: str,
              bandwidth: str = "graph") -> tuple[np.ndarray, np.ndarray]:
    """Per-candidate proximity; X, Y, D (W, C, d), σ (W,) the graph's.

    Returns (raw, signed), both (W, C): raw is the measure itself, signed is what λ
    multiplies in the greedy score (higher = preferred).
      distance_penalty (code, B3):  raw = ‖X − Y‖ (relabelled goal vs. own-step ag), signed = −raw
      rbf_to_desired (paper Eq. 4): raw = sim(X, D) = exp(−‖X − D‖²/σ_D²),          signed = raw
    with σ_D = σ (bandwidth "graph") or the mean of ‖X − D‖ over the worker's C candidates
    ("to_desired"). The graph's σ is a 1-NN distance between candidates, far below typical
    goal-to-desired distances, so under it sim(X, D) ≈ 0 for every X ≠ D (B5.7).
    """
    if mode == "distance_penalty":
        raw = np.sqrt(_sqdist(X, Y))
        return raw, -raw
    if mode == "rbf_to_desired":
        d = np.sqrt(_sqdist(X, D))
        if bandwidth == "graph":
            s = sigma
        elif bandwidth == "to_desired":
            s = d.mean(1)
        else:
            raise ValueError(f"cher.proximity_bandwidth: got {bandwidth!r}; allowed: graph | to_desired")
        raw = rbf(d, s)
        return raw, raw
    raise ValueError(f"cher.proximity: got {mode!r}; allowed: distance_penalty | rbf_to_desired")


# --------------------------------------------------------------------------------------
# stochastic greedy (Alg. 1 with B3's bookkeeping)


def n_random_steps(C: int, k: int, m: int) -> int:
    """Greedy steps that draw a random m-subset; the rest (m ≥ C − i) are exact."""
    return max(0, min(k, C - m))


def greedy_uniforms(rng: np.random.Generator, W: int, C: int, k: int, m: int) -> np.ndarray:
    """All uniforms one selection consumes: (S, W, m) with S = n_random_steps(C, k, m)."""
    return rng.random((n_random_steps(C, k, m), W, m))


@njit(cache=True)
def _draw_row(u: np.ndarray, n: int, out: np.ndarray, srt: np.ndarray) -> None:
    """m distinct positions of [0, n) into out[:m] from the m uniforms u (see ``draw_positions``).

    srt (≥ m) is scratch: the draws so far in ascending order.
    """
    m = u.shape[0]
    for q in range(m):
        # min(): u·N can round up to N for u just below 1.
        x = min(int(u[q] * (n - q)), n - q - 1)
        for p in range(q):  # step over the earlier draws in ascending order
            if x >= srt[p]:
                x += 1
        out[q] = x
        p = q  # insert x into srt[:q]
        while p > 0 and srt[p - 1] > x:
            srt[p] = srt[p - 1]
            p -= 1
        srt[p] = x


@njit(cache=True)
def draw_positions(u: np.ndarray, C: int) -> np.ndarray:
    """Ordered uniformly random m-subsets of remaining positions from uniforms.

    u: (S, W, m) in [0, 1). Returns pos (S, W, m) int: row i holds m distinct positions
    in [0, C − i). Draw q is the r_q-th (r_q = ⌊u_q·(n − q)⌋) of the positions not yet
    drawn, found by stepping r_q over the earlier draws in ascending order.
    """
    S, W, m = u.shape
    pos = np.empty((S, W, m), np.int64)
    srt = np.empty(m, np.int64)
    for i in range(S):
        for w in range(W):
            _draw_row(u[i, w], C - i, pos[i, w], srt)
    return pos


@njit(cache=True)
def _greedy_kernel(cover: np.ndarray, sim: np.ndarray, bonus: np.ndarray, u: np.ndarray, k: int,
                   coverage_quirk: bool) -> np.ndarray:
    """Compiled body of ``stochastic_greedy``: one worker after another, plain loops."""
    W, C, E = cover.shape
    S, _, m = u.shape
    out = np.empty((W, k), np.int64)
    # Inverted graph per worker (CSR): the nodes candidate c covers, ascending j (then e),
    # the order in which a per-node scan (the oracle's) meets them.
    start = np.empty(C + 1, np.int64)
    node = np.empty(C * E, np.int64)
    nsim = np.empty(C * E)
    fill = np.empty(C, np.int64)
    cov = np.empty(C)
    rem = np.empty(C, np.int64)
    pos = np.empty(C, np.int64)
    srt = np.empty(max(m, 1), np.int64)
    for w in range(W):
        start[:] = 0
        for j in range(C):
            for e in range(E):
                start[cover[w, j, e] + 1] += 1
        for c in range(C):
            start[c + 1] += start[c]
        fill[:] = start[:C]
        for j in range(C):
            for e in range(E):
                c = cover[w, j, e]
                node[fill[c]] = j
                nsim[fill[c]] = sim[w, j, e]
                fill[c] += 1
        cov[:] = 0.0
        for p in range(C):
            rem[p] = p
        for i in range(k):
            n = C - i
            if i < S:
                _draw_row(u[i, w], n, pos, srt)
                mi = m
            else:  # m ≥ n: exact greedy over all remaining, in position order
                for p in range(n):
                    pos[p] = p
                mi = n
            best = -np.inf
            win = -1
            for q in range(mi):
                c = rem[pos[q]]
                gain = 0.0
                for t in range(start[c], start[c + 1]):
                    d = nsim[t] - cov[node[t]]
                    if d > 0.0:
                        gain += d
                score = gain + bonus[w, c]
                if score > best:  # strict: the first maximum is the running best
                    best = score
                    win = q
                    if coverage_quirk:  # B3 step 3: later draws see this candidate's coverage
                        for t in range(start[c], start[c + 1]):
                            if nsim[t] > cov[node[t]]:
                                cov[node[t]] = nsim[t]
            c = rem[pos[win]]
            if not coverage_quirk:  # clean: only the winner covers
                for t in range(start[c], start[c + 1]):
                    if nsim[t] > cov[node[t]]:
                        cov[node[t]] = nsim[t]
            out[w, i] = c
            rem[pos[win]] = rem[n - 1]  # swap-remove: the last remaining fills the gap
    return out


def stochastic_greedy(graph: Graph, bonus: np.ndarray, u: np.ndarray, k: int, m: int,
                      coverage_quirk: bool) -> np.ndarray:
    """Select k of C per worker maximising F_div + bonus greedily (Alg. 1; B3).

    graph: over (W, C); bonus (W, C) = λ·signed proximity (the modular term of Eq. 6);
    u (S, W, m) from ``greedy_uniforms``. Returns (W, k) candidate indices, distinct per
    worker, in selection order.

    Step i: the drawn candidates are scored in draw order with the marginal gain
    F(c | A) = bonus_c + Σ_{j covered by c} max(0, sim_cj − cov_j) (Eq. 6), summed in
    ascending j, and the first strict maximum wins (the reference's running best with ``>``).
      coverage_quirk (B3 step 3): each time a candidate becomes the running best, cov
        is overwritten with cov ∨ that candidate's coverage and the rest of the draw is
        scored against it, so cov keeps coverage of candidates never selected.
      clean: all drawn candidates are scored against cov(A); only the winner updates cov.
    The remaining set is an array; the winner is removed by moving the last remaining
    entry into its position (the oracle does the same, so draws map to the same ids).

    Compiled with numba (``@njit(cache=True)``): the loop is sequential by definition
    (k dependent steps), so it runs as plain loops, not as k numpy steps of ~10 µs
    overhead each. First call on a machine: a 5–7 s compile (see the module docstring).
    """
    W, C = bonus.shape
    want = (n_random_steps(C, k, m), W, m)
    if not 0 <= k <= C or u.shape != want:  # the compiled loop does not check bounds
        raise ValueError(f"stochastic_greedy: k = {k} of C = {C}, u {u.shape}; need u {want}")
    u = np.ascontiguousarray(u, np.float64)
    return _greedy_kernel(np.ascontiguousarray(graph.cover, np.int64), np.ascontiguousarray(graph.sim, np.float64),
                          np.ascontiguousarray(bonus, np.float64), u, k, bool(coverage_quirk))


def top_k(signed: np.ndarray, k: int) -> np.ndarray:
    """λ = ∞ (Fig. 5 "INF", B5.11): the k best by proximity alone; ties → lower index. (W, k)."""
    return np.argsort(-signed, axis=1, kind="stable")[:, :k]


def cher_select(X: np.ndarray, Y: np.ndarray, D: np.ndarray, u: np.ndarray, *, k: int, m: int, lam: float,
                graph_k: int = 1, self_similarity: bool = False, proximity_mode: str = "distance_penalty",
                coverage_quirk: bool = True, proximity_bandwidth: str = "graph") -> tuple[np.ndarray, Graph, np.ndarray]:
    """One CHER selection for W workers (B3 / Alg. 1).

    X: (W, C, d) relabelled goals (already sliced), Y: (W, C, d) achieved goals at the
    candidates' own steps, D: (W, C, d) desired goals; u from ``greedy_uniforms``
    (unused when λ = ∞). Returns (indices (W, k), graph, raw proximity (W, C)).
    """
    graph = build_graph(X, graph_k, self_similarity)
    raw, signed = proximity(X, Y, D, graph.sigma, proximity_mode, proximity_bandwidth)
    if math.isinf(lam):
        return top_k(signed, k), graph, raw
    return stochastic_greedy(graph, lam * signed, u, k, m, coverage_quirk), graph, raw


# --------------------------------------------------------------------------------------
# the selector


class CherSelector(Selector):
    """CHER behind the selection seam: k = cfg.selected of cfg.candidates per worker (B2).

    λ schedules (``lambda``: the λ of the next call):
      per_call_epoch_reset (code, B4): λ0·(1+η)^s, s = select calls so far this epoch,
        normaliser calls included; s = 0 at every ``on_epoch_start``.
      per_call: the same without the reset.
      per_episode (paper Alg. 2 line 22): λ0·(1+η)^e, e = episodes this worker stored
        before its latest store, over the whole run; so the first cycle trains with λ0
        (Alg. 2 trains an episode before raising λ) and λ rises by (1+η)^R per cycle.
      fixed: cfg.fixed_lambda (inf = proximity-only top-k).

    Statistics (``epoch_stats``) cover training calls only: mean λ, mean raw proximity
    of the selected and of all candidates (‖g − ag‖ for distance_penalty: lower is
    closer; sim(g, desired) for rbf_to_desired: higher is closer) and F_div of the
    selected set vs. a uniformly random subset of the same size on the same graph. The
    F_div pair is computed on every ``stats_every``-th training call of the epoch
    (calls 0, 10, 20, … by default); the random subsets come from a private generator
    so statistics never shift the selection stream. Empty means are NaN.
    """

    name = "cher"

    def __init__(self, cfg: CherConfig, *, rotation: bool, stats_seed: np.random.SeedSequence,
                 stats_every: int = 10):
        self.cfg = cfg
        self.rotation = rotation
        self.selects_normalizer = bool(cfg.select_normalizer)
        self.relabel_all = bool(cfg.relabel_all)
        self.stats_every = stats_every
        self._stats_rng = np.random.Generator(np.random.PCG64(stats_seed))
        self._s = 0
        self._episodes = 0
        self._episodes_before = 0
        self._acc = self._empty_acc()
        self._snap: dict[str, np.ndarray] | None = None

    # ---- sizes ----------------------------------------------------------------------
    def n_candidates(self, k: int) -> int:
        return self.cfg.candidates  # the requested batch size is ignored (B2)

    def n_normalizer_candidates(self, k: int) -> int:
        return self.cfg.candidates if self.selects_normalizer else k

    # ---- λ --------------------------------------------------------------------------
    @property
    def lam(self) -> float:
        c = self.cfg
        if c.lambda_schedule == "fixed":
            return float(c.fixed_lambda)
        e = self._episodes_before if c.lambda_schedule == "per_episode" else self._s
        return c.lambda0 * (1.0 + c.eta) ** e if c.lambda0 else 0.0

    def on_epoch_start(self, epoch: int) -> None:
        if self.cfg.lambda_schedule == "per_call_epoch_reset":
            self._s = 0  # train.py resets the counter every epoch (B4)

    def on_store(self, slots: np.ndarray, ag: np.ndarray) -> None:
        self._episodes_before = self._episodes
        self._episodes += int(slots.shape[1])

    # ---- selection ------------------------------------------------------------------
    def _vectors(self, a: np.ndarray) -> np.ndarray:
        a = np.asarray(a, np.float64)
        if self.rotation:
            if a.shape[-1] < 7:
                raise ValueError(f"cher.goal_slice: rotation needs 7-D goals (pos + quaternion), got {a.shape[-1]}-D")
            a = a[..., ROTATION]
        return a

    def select(self, cands: Candidates, rng: np.random.Generator, for_normalizer: bool = False) -> np.ndarray:
        W, C = cands.relabelled.shape
        if for_normalizer and not self.selects_normalizer:
            return super().select(cands, rng, for_normalizer)  # plain HER normaliser samples
        c = self.cfg
        k = c.selected
        if C < k:
            raise ValueError(f"cher.selected = {k} but only {C} candidates were drawn")
        lam = self.lam
        X, Y, D = self._vectors(cands.g), self._vectors(cands.ag), self._vectors(cands.desired)
        u = greedy_uniforms(rng, W, C, k, c.m) if not math.isinf(lam) else None
        idx, graph, raw = cher_select(X, Y, D, u, k=k, m=c.m, lam=lam, graph_k=c.graph_k,
                                      self_similarity=c.self_similarity, proximity_mode=c.proximity,
                                      coverage_quirk=c.coverage_quirk, proximity_bandwidth=c.proximity_bandwidth)
        self._s += 1  # B2 step 4: every sampler call, the normaliser's included
        if not for_normalizer:
            self._record(cands, idx, graph, raw, lam)
        return idx

    # ---- statistics -----------------------------------------------------------------
    @staticmethod
    def _empty_acc() -> dict[str, float]:
        return {"calls": 0, "lam": 0.0, "prox_sel": 0.0, "prox_all": 0.0, "fl_calls": 0, "fl_sel": 0.0, "fl_rand": 0.0}

    def _record(self, cands: Candidates, idx: np.ndarray, graph: Graph, raw: np.ndarray, lam: float) -> None:
        a = self._acc
        W, C = raw.shape
        k = idx.shape[1]
        if a["calls"] % self.stats_every == 0:
            sel = np.zeros((W, C), bool)
            sel[np.arange(W)[:, None], idx] = True
            keys = self._stats_rng.random((W, C))
            rnd = np.zeros((W, C), bool)
            rnd[np.arange(W)[:, None], np.argsort(keys, 1)[:, :k]] = True
            a["fl_sel"] += float(facility_location(graph, sel).mean())
            a["fl_rand"] += float(facility_location(graph, rnd).mean())
            a["fl_calls"] += 1
        a["calls"] += 1
        a["lam"] += lam
        a["prox_sel"] += float(np.take_along_axis(raw, idx, 1).mean())
        a["prox_all"] += float(raw.mean())
        self._snap = {"candidates": np.array(cands.g[0], np.float32), "selected_idx": idx[0].copy(),
                      "desired": np.array(cands.desired[0], np.float32)}

    def epoch_stats(self) -> dict[str, float]:
        a = self._acc
        mean = lambda key, n: a[key] / n if n else math.nan  # noqa: E731
        out = {
            M.LAMBDA: mean("lam", a["calls"]),
            M.PROX_SELECTED: mean("prox_sel", a["calls"]),
            M.PROX_ALL: mean("prox_all", a["calls"]),
            M.FL_SELECTED: mean("fl_sel", a["fl_calls"]),
            M.FL_RANDOM: mean("fl_rand", a["fl_calls"]),
        }
        self._acc = self._empty_acc()
        return out

    def snapshot(self) -> dict[str, np.ndarray] | None:
        if self._snap is None:
            return None
        g = self._snap["candidates"]
        mask = np.zeros(g.shape[0], bool)
        mask[self._snap["selected_idx"]] = True
        return {"candidates": g.copy(), "selected": mask, "desired": self._snap["desired"].copy()}

    # ---- checkpoint -----------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {
            "s": self._s,
            "episodes": self._episodes,
            "episodes_before": self._episodes_before,
            "stats_rng": copy.deepcopy(self._stats_rng.bit_generator.state),
            "acc": dict(self._acc),
            "snapshot": None if self._snap is None else {k: v.copy() for k, v in self._snap.items()},
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._s = int(state["s"])
        self._episodes = int(state["episodes"])
        self._episodes_before = int(state["episodes_before"])
        self._stats_rng.bit_generator.state = copy.deepcopy(state["stats_rng"])
        self._acc = dict(state["acc"])
        snap = state["snapshot"]
        self._snap = None if snap is None else {k: np.array(v) for k, v in snap.items()}

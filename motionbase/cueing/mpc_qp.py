"""The quadratic programme of model-predictive cueing: prediction model, block costs, OSQP solver.

The formulation is described in :mod:`motionbase.cueing.mpc` (the description, state and the
per-sample loop live there); this module builds the pieces of one update's QP that do not change
between updates, once per sample interval:

* :func:`organ_realisation`: a vestibular organ as unit-DC-gain lags, fast poles residualised;
* :func:`prediction_model`: ``ż = A z + B a + E r``, ``e = H z + G a + F r``;
* :func:`discretise`: the exact block model for a held command and reference;
* :func:`integrated_cost`: the exact integral of the quadratic cost over a block (Van Loan 1978);
* :func:`terminal_cost`: the infinite-horizon cost-to-go with the reference held;
* :class:`MPCProblem`: the sparse QP (variables, constraint pattern, the slots the actuator
  Jacobian fills at each update) and the OSQP solver.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import osqp
from scipy import linalg, signal, sparse

from motionbase.cueing.filters import ContinuousFilter
from motionbase.cueing.perception import vestibular_model
from motionbase.rotations import skew

if TYPE_CHECKING:
    from motionbase.cueing.mpc import MPCCueing

__all__ = [
    "MPCProblem",
    "block_lengths",
    "discretise",
    "integrated_cost",
    "organ_realisation",
    "prediction_model",
    "terminal_cost",
]


def block_lengths(first: float, horizon: float, blocks: int) -> np.ndarray:
    """Move-blocking lengths: ``first``, then growing geometrically so that they sum to ``horizon``.

    Examples
    --------
    >>> h = block_lengths(0.02, 3.0, 25)
    >>> round(float(h.sum()), 9), float(h[0])
    (3.0, 0.02)
    """
    if first * blocks >= horizon:
        return np.full(blocks, first)
    lo, hi = 1.0, 2.0
    while first * (hi**blocks - 1.0) / (hi - 1.0) < horizon:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if first * (mid**blocks - 1.0) / (mid - 1.0) < horizon:
            lo = mid
        else:
            hi = mid
    h = first * hi ** np.arange(blocks)
    h[1:] *= (horizon - first) / h[1:].sum()
    return h


def organ_realisation(tf: ContinuousFilter, fastest: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """A well-scaled, reduced realisation of a vestibular organ: one unit-DC-gain lag per slow pole.

    ``H(s) = D + Σ r_i / (s − p_i)`` (partial fractions, real distinct stable poles) is realised as
    ``ẋ_i = p_i x_i − p_i u``, ``y = Σ (r_i / −p_i) x_i + D u``: every state is a low-pass copy of the
    input, on the input's scale (the controllable canonical form of ``tf2ss`` has output
    coefficients up to 2·10³ for the canals and makes the QP too ill-conditioned for ADMM).
    A pole faster than ``fastest`` rad/s is residualised (its lag taken as settled, its DC gain
    ``r_i / −p_i`` added to ``D``): the command is held for an update interval, so the controller
    cannot act at those frequencies, and each such pole would add a state per block (Telban &
    Cardullo's 5 ms canal and 16 ms otolith lags, at 50 Hz updates).
    """
    r, p, k = signal.residue(np.array(tf.num), np.array(tf.den))
    if np.any(np.abs(p.imag) > 1e-9) or np.any(p.real >= 0.0) or len(set(np.round(p.real, 9))) != len(p):
        A, B, C, D = signal.tf2ss(np.array(tf.num), np.array(tf.den))  # general fallback
        return A, B[:, 0], C[0], float(D[0, 0])
    p, r = p.real, r.real
    D = float(k[0]) if len(k) else 0.0
    fast = -p > fastest
    D += float(np.sum(r[fast] / -p[fast]))
    p, r = p[~fast], r[~fast]
    return np.diag(p), -p, r / -p, D


def prediction_model(model: MPCCueing, fastest: float = math.inf) -> tuple[np.ndarray, ...]:
    """``A, B, E, H, G, F`` of ``ż = A z + B a + E r``, ``e = H z + G a + F r`` (module docstring)."""
    vest = vestibular_model(model.vestibular)
    organs = [organ_realisation(tf, fastest) for tf in vest.otolith + vest.canal]
    sizes = [o[0].shape[0] for o in organs]
    no = sum(sizes)
    n = no + 12
    ip, iv = no, no + 6
    A, B, E = np.zeros((n, n)), np.zeros((n, 6)), np.zeros((n, 6))
    H, G, F = np.zeros((6, n)), np.zeros((6, 6)), np.zeros((6, 6))
    A[ip : ip + 6, iv : iv + 6] = np.eye(6)
    B[iv : iv + 6] = np.eye(6)
    g = model.gravity
    # Simulator cue at the pilot's head r (platform axes) as a function of (z, a):
    # f_s = a[:3] + ε × r + tilt(p) (the ω × (ω × r) term is second order), ω_s = ṗ[3:].
    Sz, Sa = np.zeros((6, n)), np.zeros((6, 6))
    Sa[:3, :3] = np.eye(3)
    Sa[:3, 3:] = -skew(np.asarray(model.stewart_rig.reference_point, dtype=float))
    Sz[0, ip + 4] = g  # f_x = a_x + g θ
    Sz[1, ip + 3] = -g  # f_y = a_y − g φ
    Sz[3:, iv + 3 : iv + 6] = np.eye(3)
    start = 0
    for axis, (Ao, Bo, Co, Do) in enumerate(organs):
        s = slice(start, start + sizes[axis])
        A[s, s] = Ao
        A[s] -= np.outer(Bo, Sz[axis])
        B[s] -= np.outer(Bo, Sa[axis])
        E[s, axis] = Bo
        H[axis, s] = Co
        H[axis] -= Do * Sz[axis]
        G[axis] -= Do * Sa[axis]
        F[axis, axis] = Do
        start += sizes[axis]
    return A, B, E, H, G, F


def discretise(A: np.ndarray, B: np.ndarray, E: np.ndarray, h: float) -> tuple[np.ndarray, ...]:
    n, m = A.shape[0], B.shape[1] + E.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = A, np.hstack([B, E])
    phi = linalg.expm(aug * h)
    return phi[:n, :n], phi[:n, n : n + B.shape[1]], phi[:n, n + B.shape[1] :]


def integrated_cost(A: np.ndarray, Bu: np.ndarray, Qc: np.ndarray, h: float) -> np.ndarray:
    """``∫₀ʰ [x(τ); u]ᵀ Qc [x(τ); u] dτ`` as a quadratic form in ``[x(0); u]`` (Van Loan 1978).

    ``ẋ = A x + Bu u`` with ``u`` held over the block.  The exact integral instead of ``h ×`` the
    block-end value: with the canals' 5 ms pole, an end-point cost lets the optimiser hide a
    perceived error between the block ends (it did: 25 % yaw-rate error with a zero cost).
    """
    n, m = A.shape[0], Bu.shape[1]
    Abar = np.zeros((n + m, n + m))
    Abar[:n, :n], Abar[:n, n:] = A, Bu
    k = n + m
    # Van Loan's exponential holds e^{±A h}: with the 200 rad/s canal pole and 0.3 s blocks that is
    # 1e26 apart.  So integrate over h / 2^d (|A| h / 2^d ≤ 0.5) and double d times:
    # W(2τ) = W(τ) + Φ(τ)ᵀ W(τ) Φ(τ), exact for a time-invariant system.
    halvings = max(0, math.ceil(math.log2(max(np.abs(np.linalg.eigvals(A)).max() * h / 0.5, 1.0))))
    tau = h / 2.0**halvings
    van_loan = np.zeros((2 * k, 2 * k))
    van_loan[:k, :k], van_loan[:k, k:], van_loan[k:, k:] = -Abar.T, Qc, Abar
    phi = linalg.expm(van_loan * tau)
    step, W = phi[k:, k:], phi[k:, k:].T @ phi[:k, k:]
    for _ in range(halvings):
        W = W + step.T @ W @ step
        step = step @ step
    return 0.5 * (W + W.T)


def terminal_cost(
    Ad: np.ndarray, Bd: np.ndarray, Ed: np.ndarray, W: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """Cost-to-go ``zᵀ P z + 2 zᵀ Π r`` beyond the horizon: infinite-horizon LQ with ``r`` held.

    ``P`` solves the discrete Riccati equation of the block model ``z⁺ = A z + B a + E r`` with the
    block's integrated cost ``W`` (cross terms included); with ``K`` the LQ gain,
    ``Π = (I − (A − BK)ᵀ)⁻¹ [W_zr + AᵀPE − Kᵀ (W_ar + BᵀPE)]`` is the linear term of the value
    function for a constant ``r`` (derived from the Bellman equation).  Without it a 3-s horizon is
    myopic: it banks the platform with the aircraft and cannot see the long return at the
    tilt-rate limit (B737 turns: a 4.6-threshold false sway cue).  ``None`` when the Riccati
    equation has no stabilising solution (e.g. no washout weight at all: nothing pulls the
    platform home, and the horizon alone is the design).
    """
    n, m = Bd.shape
    Wzz, Wza, Wzr = W[:n, :n], W[:n, n : n + m], W[:n, n + m :]
    Waa, War = W[n : n + m, n : n + m], W[n : n + m, n + m :]
    try:
        P = linalg.solve_discrete_are(Ad, Bd, Wzz, Waa, s=Wza)
        G = Waa + Bd.T @ P @ Bd
        K = np.linalg.solve(G, Wza.T + Bd.T @ P @ Ad)
        closed = Ad - Bd @ K
        if not np.all(np.isfinite(P)) or np.max(np.abs(np.linalg.eigvals(closed))) >= 1.0 - 1e-9:
            return None
        Pi = np.linalg.solve(np.eye(n) - closed.T, Wzr + Ad.T @ P @ Ed - K.T @ (War + Bd.T @ P @ Ed))
    except (np.linalg.LinAlgError, ValueError):
        return None
    return 0.5 * (P + P.T), Pi


class MPCProblem:
    """The QP of one sample interval: block models, cost, constraint pattern and the OSQP solver."""

    def __init__(self, model: MPCCueing, dt: float) -> None:
        self.dt = dt
        self.head = np.asarray(model.stewart_rig.reference_point, dtype=float)
        self.every = max(1, round(1.0 / (model.update_rate * dt)))
        self.h = block_lengths(self.every * dt, model.horizon, int(model.blocks))
        self.mid = np.cumsum(self.h) - 0.5 * self.h
        A, B, E, H, G, F = prediction_model(model, fastest=0.5 / (self.every * dt))
        self.nz = nz = A.shape[0]
        self.ip, self.iv = nz - 12, nz - 6
        self.sample = discretise(A, B, E, dt)
        N = self.N = len(self.h)
        blocks = [discretise(A, B, E, float(h)) for h in self.h]
        self.Ed = np.array([b[2] for b in blocks])
        nx = N * nz
        self.nu0 = nu0 = nx  # first control column
        self.ns0 = ns0 = nx + 6 * N  # first slack column
        nvar = ns0 + 2 * N
        self.nvar = nvar
        w = model.weights
        # Integrand [z; a; r]ᵀ Qc [z; a; r]: perceived error e = H z + G a + F r, washout on p and ṗ, control.
        Q = np.diag(w.force_error + w.rate_error)
        HGF = np.hstack([H, G, F])
        Qc = HGF.T @ Q @ HGF
        Qc[self.ip : self.ip + 6, self.ip : self.ip + 6] += np.diag(w.position)
        Qc[self.iv : self.iv + 6, self.iv : self.iv + 6] += np.diag(w.velocity)
        Qc[nz : nz + 6, nz : nz + 6] += np.diag(w.acceleration)
        cost = [integrated_cost(A, np.hstack([B, E]), Qc, float(h)) for h in self.h]
        z_, a_, r_ = slice(0, nz), slice(nz, nz + 6), slice(nz + 6, nz + 12)
        # Block k's cost is a form in its start state (z_{k-1}, or the known z0 for k = 0), a_k and r_k.
        self.cost_z0a = cost[0][z_, a_]  # times z0: block 0's linear term in a_0
        Ad_last, Bd_last, Ed_last = blocks[-1]
        self.terminal = terminal_cost(Ad_last, Bd_last, Ed_last, cost[-1])
        self.cost_zr = np.array([c[z_, r_] for c in cost])  # times r_k: the linear term in z_{k-1}
        self.cost_ar = np.array([c[a_, r_] for c in cost])  # times r_k: the linear term in a_k
        P = sparse.lil_matrix((nvar, nvar))
        for k in range(N):
            us = slice(nu0 + 6 * k, nu0 + 6 * k + 6)
            P[us, us] = 2.0 * cost[k][a_, a_]
            if k > 0:
                zs = slice((k - 1) * nz, k * nz)
                P[zs, zs] = 2.0 * cost[k][z_, z_]
                P[zs, us] = 2.0 * cost[k][z_, a_]
                P[us, zs] = 2.0 * cost[k][a_, z_]
        if self.terminal is not None:  # on the state at the end of the horizon
            zN = slice((N - 1) * nz, N * nz)
            P[zN, zN] = 2.0 * self.terminal[0]
        P = sparse.triu(sparse.csc_matrix(P), format="csc")
        P.eliminate_zeros()
        # Constraint rows: dynamics (N nz), lengths, velocities, accelerations (6N each), tilt rate (4N), s ≥ 0 (2N).
        rows, cols, vals, mslots = [], [], [], []

        def add(r0: int, c0: int, block: np.ndarray, changing: bool = False) -> None:
            for i in range(block.shape[0]):
                for j in range(block.shape[1]):
                    if changing or block[i, j] != 0.0:
                        if changing:
                            mslots.append(len(vals))
                        rows.append(r0 + i)
                        cols.append(c0 + j)
                        vals.append(block[i, j])

        eye = np.eye(nz)
        for k, (Ad, Bd, _) in enumerate(blocks):
            add(k * nz, k * nz, eye)
            if k > 0:
                add(k * nz, (k - 1) * nz, -Ad)
            add(k * nz, nu0 + 6 * k, -Bd)
        self.A0 = blocks[0][0]
        self.rl, self.rv, self.ra = nx, nx + 6 * N, nx + 12 * N
        ones = np.ones((6, 6))
        for k in range(N):
            add(self.rl + 6 * k, k * nz + self.ip, ones, True)
            add(self.rv + 6 * k, k * nz + self.iv, ones, True)
            add(self.ra + 6 * k, nu0 + 6 * k, ones, True)
        self.rt = rt = nx + 18 * N
        for k in range(N):
            for a in range(2):  # roll, pitch: v − s ≤ r + λ and v + s ≥ r − λ
                r = rt + 4 * k + 2 * a
                add(r, k * nz + self.iv + 3 + a, np.array([[1.0], [1.0]]))
                add(r, ns0 + 2 * k + a, np.array([[-1.0], [1.0]]))
        self.rs = rs = rt + 4 * N
        add(rs, ns0, np.eye(2 * N))
        self.m = rs + 2 * N
        ids = np.arange(1, len(vals) + 1, dtype=float)
        Aid = sparse.csc_matrix((ids, (rows, cols)), shape=(self.m, nvar))
        self.perm = (Aid.data - 1).astype(np.int64)  # csc order → our order
        self.vals = np.array(vals)
        self.mslots = np.array(mslots, dtype=np.int64).reshape(N, 3, 6, 6)
        self.q = np.zeros(nvar)
        self.q[ns0:] = model.tilt_rate_penalty * np.repeat(self.h, 2)
        lo, hi = np.full(self.m, -np.inf), np.full(self.m, np.inf)
        lo[: self.rl] = hi[: self.rl] = 0.0
        lo[rs:] = 0.0
        self.P, self.lo0, self.hi0 = P, lo, hi
        self.Aind, self.Aptr = Aid.indices, Aid.indptr
        self.settings: dict[str, Any] = dict(
            verbose=False,
            adaptive_rho=True,
            adaptive_rho_interval=25,  # a fixed interval (OSQP's default adapts on the setup time: machine-dependent)
            rho=model.rho,
            eps_abs=model.eps,
            eps_rel=model.eps,
            max_iter=int(model.max_iter),
            polishing=True,  # one reduced KKT solve: the exact optimum for the active set ADMM found
            **({"time_limit": model.time_limit} if model.time_limit > 0.0 else {}),
        )
        self.fresh = bool(model.reproducible)
        A = sparse.csc_matrix((self.vals[self.perm], self.Aind, self.Aptr), shape=(self.m, nvar))
        self.solver = osqp.OSQP()
        self.solver.setup(P, self.q, A, lo, hi, **self.settings)

    def solve(
        self,
        q: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        vals: np.ndarray,
        x0: np.ndarray,
        y0: np.ndarray,
        rho: float,
    ) -> tuple[Any, float]:
        """Update the persistent OSQP solver (or set up a fresh one if ``reproducible``), warm start, solve.

        ``rho`` is the state's step size (adaptive ρ changes it during a solve): the solver starts from
        it, so the result depends on the state and not on which run used the cached solver last; the
        extra factorisation that setting it costs is paid only when the two differ (they do not, in
        one sequential run).  Returns the OSQP result and the ρ the solver ended with.

        OSQP's in-place update of the constraint matrix re-scales the data starting from the solver's
        previous (scaled) copy, which leaves round-off (~1e-10 in the solution) that depends on the
        solver's history; a fresh solver per update depends on the state alone (bit-for-bit), at the
        price of a full setup.
        """
        if self.fresh:
            A = sparse.csc_matrix((vals[self.perm], self.Aind, self.Aptr), shape=(self.m, self.nvar))
            solver = osqp.OSQP()
            solver.setup(self.P, q, A, lo, hi, **{**self.settings, "rho": rho})
        else:
            solver = self.solver
            if solver._solver.get_settings().rho != rho:
                solver.update_settings(rho=rho)
            solver.update(q=q, l=lo, u=hi, Ax=vals[self.perm])
        solver.warm_start(x=x0, y=y0)
        result = solver.solve(raise_error=False)
        return result, float(solver._solver.get_settings().rho)

"""Fixed-step integrator of the delayed nip model (docs/model.md eqs. (11)-(12)).

Classical RK4 in time; the delayed value y(t − τ), y = x1 − x2, at each stage is taken from
the stored history by cubic Hermite interpolation between grid points, using the stored y
and its exact derivative y' = v1 − v2. Interpolation error is O(dt⁴), so the scheme is
fourth order overall for smooth solutions (tests/test_integrator.py measures the order).

Two APIs share the same kernels (:mod:`nip_twin.model`):

* :class:`NipIntegrator` — streaming, one nip: ``advance(duration)`` returns the new samples
  and keeps only one revolution of history (constant memory). Parameters may change between
  calls (:meth:`NipIntegrator.set_parameters`).
* :func:`simulate_ensemble` — many parameter points at once: a compiled loop over members
  and steps ("numba", the default with numba), the same over the cores ("numba-parallel"),
  or vectorised over the members in numpy ("numpy"); they agree to rounding.

**Delay as one revolution of the cover.** The regenerative term reads the indentation that
the cover point now in the nip received one revolution earlier. The history stores, with each
grid point, the travelled arc length s(t) = ∫v dt; the delayed time t_d satisfies
s(t_d) = s(t) − C. At constant speed this is t − C/v; after a speed change the delay moves
continuously from C/v_old to C/v_new over one revolution (the cover keeps its imprint).

**Parameter changes between calls.** The state and the history are deviations from the
static equilibrium; on a change of thickness or load the nominal state (δ0, N0) is
recomputed and the deviations are kept (a quasi-static switch to the new equilibrium).
The cover circumference cannot change during a run.

**Kicks.** :meth:`NipIntegrator.kick` adds a displacement and/or velocity jump to the
current state. The history keeps left and right values at every grid point, so the jump is
represented exactly (the delayed term sees the jump one revolution later).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import HAVE_NUMBA, jit
from .model import D0, TWO_R, contact_force, pack, rk4_step
from .params import NipParameters

if HAVE_NUMBA:  # pragma: no cover - depends on the environment
    import numba

    _prange = numba.prange

    def _jit_parallel(func):
        return numba.njit(parallel=True, cache=True)(func)

else:  # pragma: no cover
    _prange = range
    _jit_parallel = jit

__all__ = ["DEFAULT_DT_S", "Samples", "NipIntegrator", "simulate", "simulate_sampled", "sample_step",
           "advance_with_changes", "concatenate_samples",
           "simulate_ensemble", "ENSEMBLE_BACKENDS"]

#: Default step [s]: 1/10 000 s gives ≈ 120 steps per period at the ≈ 82 Hz nip mode
#: (ω dt ≈ 0.05); see docs/parameters.md for the measured error against jitcdde.
DEFAULT_DT_S = 1.0e-4

# Columns recorded by the ensemble kernels: state after the step and y(t − τ) at that time.
_X1, _V1, _X2, _V2, _YD = range(5)
# Rows written by the streaming kernel: x1, v1, x2, v2, δ, a, N, t (contact_lost apart).
_STREAM_ROWS = 8

#: Ensemble back ends of :func:`simulate_ensemble` ("auto": "numba" where numba is installed
#: and enabled, else "numpy").
ENSEMBLE_BACKENDS = ("auto", "numpy", "numba", "numba-parallel")


@dataclass(frozen=True)
class Samples:
    """Samples of a run (arrays of equal length, SI): time t [s], displacements x1, x2 [m],
    velocities v1, v2 [m/s], penetration δ [m], contact half-width a [m], contact force N
    [N], and ``contact_lost`` (N == 0: the rolls are apart or the contact carries no load)."""

    t: np.ndarray
    x1: np.ndarray
    v1: np.ndarray
    x2: np.ndarray
    v2: np.ndarray
    delta: np.ndarray
    half_width: np.ndarray
    force: np.ndarray
    contact_lost: np.ndarray

    def __len__(self) -> int:
        return len(self.t)

    def as_dict(self) -> dict[str, np.ndarray]:
        return {f: getattr(self, f) for f in self.__dataclass_fields__}


def _samples(t, rec, params: NipParameters, pv=None) -> Samples:
    if pv is None:
        pv = pack(params)
    x1, v1, x2, v2, yd = (rec[..., i] for i in range(5))
    d0 = params.penetration_m
    delta = d0 + x1 - x2
    force = contact_force(delta, d0 + yd, v1 - v2, pv)
    half_width = np.sqrt(2.0 * params.equivalent_radius_m * np.maximum(delta, 0.0))
    return Samples(t, x1, v1, x2, v2, delta, half_width, force, ~(force > 0.0))


@jit
def _hermite(y0, p0, y1, p1, theta, dt):
    """Cubic Hermite interpolant on [t0, t0 + dt] at t0 + θ dt from values and derivatives."""
    t2 = theta * theta
    t3 = t2 * theta
    return ((2.0 * t3 - 3.0 * t2 + 1.0) * y0 + (t3 - 2.0 * t2 + theta) * dt * p0
            + (3.0 * t2 - 2.0 * t3) * y1 + (t3 - t2) * dt * p1)


@jit
def _delayed(target, j, hs, hyl, hyr, hpl, hpr, cap, dt):
    """y at arc length ``target``; advances the interval pointer j (absolute index)."""
    # Ring indices are advanced by compare-and-wrap (one modulo per call, not per probe).
    i0 = j % cap
    i1 = i0 + 1
    if i1 == cap:
        i1 = 0
    while hs[i1] <= target:
        j += 1
        i0 = i1
        i1 += 1
        if i1 == cap:
            i1 = 0
    theta = (target - hs[i0]) / (hs[i1] - hs[i0])
    return _hermite(hyr[i0], hpr[i0], hyl[i1], hpl[i1], theta, dt), j


@jit
def _advance_kernel(state, hs, hyl, hyr, hpl, hpr, k, j, speed, circ, dt, n_steps,
                    record_every, countdown, first, pv, out, lost):
    """n_steps RK4 steps of one nip; history ring buffers of capacity len(hs).

    state: (x1, v1, x2, v2), updated in place. k: absolute index of the current grid point;
    j: interval pointer for the delayed lookup. The first step recorded is step number
    ``countdown`` (1-based), then every ``record_every``-th; ``first`` is the number of steps
    taken before this call. A recorded step writes column n of ``out`` (shape (8, rows)):
    x1, v1, x2, v2, δ, a, N after the step (N with y(t − τ) at that time, as :func:`_samples`
    computes it) and t = step number × dt, and ``lost[n] = not N > 0``. Returns (k, j, number
    of columns written).
    """
    cap = hs.shape[0]
    x1, v1, x2, v2 = state[0], state[1], state[2], state[3]
    d0 = pv[D0]
    two_r = pv[TWO_R]
    i = k % cap
    s_now = hs[i]
    n_out = 0
    for step in range(n_steps):
        base = s_now - circ
        yd0, j = _delayed(base, j, hs, hyl, hyr, hpl, hpr, cap, dt)
        ydh, j = _delayed(base + 0.5 * speed * dt, j, hs, hyl, hyr, hpl, hpr, cap, dt)
        yd1, jj = _delayed(base + speed * dt, j, hs, hyl, hyr, hpl, hpr, cap, dt)
        x1, v1, x2, v2 = rk4_step(x1, v1, x2, v2, yd0, ydh, yd1, dt, pv)
        k += 1
        s_now = s_now + speed * dt
        i += 1
        if i == cap:
            i = 0
        hs[i] = s_now
        y = x1 - x2
        yp = v1 - v2
        hyl[i] = y
        hyr[i] = y
        hpl[i] = yp
        hpr[i] = yp
        countdown -= 1
        if countdown == 0:
            countdown = record_every
            delta = d0 + x1 - x2
            out[0, n_out] = x1
            out[1, n_out] = v1
            out[2, n_out] = x2
            out[3, n_out] = v2
            out[4, n_out] = delta
            out[5, n_out] = math.sqrt(two_r * max(delta, 0.0))
            force = contact_force(delta, d0 + yd1, yp, pv)
            out[6, n_out] = force
            out[7, n_out] = (first + step + 1) * dt   # exact step number times dt
            lost[n_out] = not (force > 0.0)
            n_out += 1
    state[0], state[1], state[2], state[3] = x1, v1, x2, v2
    return k, j, n_out


class NipIntegrator:
    """Streaming integrator of one nip (constant memory: one revolution of history).

    Parameters
    ----------
    params : NipParameters
    dt_s : float
        Fixed step [s] (default :data:`DEFAULT_DT_S`); must be below τ/4.
    initial : sequence of 4 floats
        State (x1 [m], v1 [m/s], x2 [m], v2 [m/s]) at t = 0, relative to equilibrium.
    past : {"constant", "equilibrium"} or callable
        History for t < 0: the initial state held constant (smooth start, the default), the
        equilibrium (the initial state is then a jump at t = 0), or a function
        ``past(theta) -> (y, y')`` of θ ∈ [−τ, 0] (arrays in, arrays out) giving
        y = x1 − x2 [m] and its rate [m/s]; ``initial`` is then the state at t = 0.
    record_every : int
        Keep every n-th step in the returned samples (e.g. steps of 0.1 ms, samples at 1 kHz).
    """

    def __init__(self, params: NipParameters, dt_s: float = DEFAULT_DT_S,
                 initial=(0.0, 0.0, 0.0, 0.0), past: str = "constant", record_every: int = 1):
        if not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s) and dt_s > 0):
            raise ValueError(f"dt_s = {dt_s!r} must be a positive finite step in seconds")
        if dt_s > params.delay_s / 4:
            raise ValueError(f"dt_s = {dt_s:g} s is too coarse: must be <= τ/4 = {params.delay_s / 4:g} s")
        if not (isinstance(record_every, int) and record_every >= 1):
            raise ValueError(f"record_every = {record_every!r} must be an integer >= 1")
        if not callable(past) and past not in ("constant", "equilibrium"):
            raise ValueError(f"past = {past!r} must be 'constant', 'equilibrium' or a function")
        state = np.array(initial, dtype=float)
        if state.shape != (4,) or not np.all(np.isfinite(state)):
            raise ValueError(f"initial = {initial!r} must be 4 finite numbers (x1, v1, x2, v2)")
        self.dt = float(dt_s)
        self.record_every = record_every
        self._params = params
        self._pv = pack(params)
        self._state = state
        cap = self._capacity_for(params.speed_mps)
        self._hs = params.speed_mps * self.dt * (np.arange(cap, dtype=float) - (cap - 1))
        y, yp = state[0] - state[2], state[1] - state[3]
        if callable(past):
            theta = self.dt * (np.arange(cap, dtype=float) - (cap - 1))
            hy, hp = (np.array(np.broadcast_to(a, theta.shape), dtype=float) for a in past(theta))
            if not (np.all(np.isfinite(hy)) and np.all(np.isfinite(hp))):
                raise ValueError("past(theta) returned non-finite values")
            left = (hy[-1], hp[-1])
        else:
            hy = np.full(cap, y if past == "constant" else 0.0)
            hp = np.full(cap, yp if past == "constant" else 0.0)
            left = (y, yp) if past == "constant" else (0.0, 0.0)
        self._hyl, self._hpl = hy, hp
        self._hyr, self._hpr = hy.copy(), hp.copy()
        self._hyr[-1], self._hpr[-1] = y, yp
        self._hyl[-1], self._hpl[-1] = left
        self._k = cap - 1          # absolute index of the current grid point (ring index k % cap)
        self._j = 0                # interval pointer of the delayed lookup
        self._steps = 0            # steps taken since t = 0

    # -------------------------------------------------------------- properties
    @property
    def params(self) -> NipParameters:
        return self._params

    @property
    def time_s(self) -> float:
        """Current time [s] (steps × dt, exact multiple of the step)."""
        return self._steps * self.dt

    @property
    def state(self) -> np.ndarray:
        """Copy of the current state (x1, v1, x2, v2) relative to equilibrium."""
        return self._state.copy()

    @property
    def history_capacity(self) -> int:
        """Number of stored grid points (memory is O(this), independent of run length)."""
        return len(self._hs)

    def _capacity_for(self, speed: float) -> int:
        return int(math.ceil(self._params.cover_circumference_m / (speed * self.dt))) + 8

    # -------------------------------------------------------------- stepping
    def advance(self, duration_s: float) -> Samples:
        """Integrate ``duration_s`` further (rounded to whole steps) and return the new samples."""
        if not (math.isfinite(duration_s) and duration_s >= 0):
            raise ValueError(f"duration_s = {duration_s!r} must be finite and >= 0")
        n = int(math.floor(duration_s / self.dt + 1e-9))
        return self.advance_steps(n)

    def advance_steps(self, n_steps: int) -> Samples:
        """Take ``n_steps`` steps and return the recorded samples among them."""
        p = self._params
        self._rebase()
        first = self._steps
        re = self.record_every
        # Record the steps whose absolute number is a multiple of record_every.
        n_rec = (first + n_steps) // re - first // re
        out = np.empty((_STREAM_ROWS, n_rec))
        lost = np.empty(n_rec, dtype=np.bool_)
        countdown = re - first % re
        self._k, self._j, written = _advance_kernel(
            self._state, self._hs, self._hyl, self._hyr, self._hpl, self._hpr, self._k, self._j,
            p.speed_mps, p.cover_circumference_m, self.dt, n_steps, re, countdown, first, self._pv,
            out, lost)
        self._steps += n_steps
        return Samples(out[7], out[0], out[1], out[2], out[3], out[4], out[5], out[6], lost)

    def _rebase(self) -> None:
        """Keep the stored arc lengths small so their rounding error stays negligible."""
        s_now = self._hs[self._k % len(self._hs)]
        if s_now > 1.0e4:
            shift = math.floor(s_now)
            self._hs -= shift

    # -------------------------------------------------------------- changes between calls
    def set_parameters(self, params: NipParameters) -> None:
        """Switch to new parameters from the current time on (speed, thickness, load, ...).

        See the module docstring for what the history does. Raises ValueError if the cover
        circumference changes or the step is too coarse for the new delay.
        """
        if params.cover_circumference_m != self._params.cover_circumference_m:
            raise ValueError("cover_circumference_m cannot change during a run "
                             f"({self._params.cover_circumference_m:g} -> {params.cover_circumference_m:g} m)")
        if self.dt > params.delay_s / 4:
            raise ValueError(f"dt_s = {self.dt:g} s is too coarse for τ = {params.delay_s:g} s")
        need = self._capacity_for(params.speed_mps)
        if need > len(self._hs):
            self._grow(need)
        self._params = params
        self._pv = pack(params)

    def _grow(self, new_cap: int) -> None:
        """Re-lay the ring buffers into a larger capacity, preserving absolute indices."""
        cap = len(self._hs)
        old = np.arange(self._k - cap + 1, self._k + 1)
        for name in ("_hs", "_hyl", "_hyr", "_hpl", "_hpr"):
            arr = getattr(self, name)
            new = np.empty(new_cap)
            vals = arr[old % cap]
            new[old % new_cap] = vals
            # Slots older than the old window are never read (the pointer j is inside it);
            # fill them with the oldest value for tidiness.
            missing = np.arange(self._k - new_cap + 1, self._k - cap + 1)
            new[missing % new_cap] = vals[0] if name != "_hs" else vals[0] - 1e300
            setattr(self, name, new)

    def kick(self, dx1_m: float = 0.0, dx2_m: float = 0.0, dv1_mps: float = 0.0, dv2_mps: float = 0.0) -> None:
        """Add a displacement [m] and/or velocity [m/s] jump to the current state."""
        d = np.array([dx1_m, dv1_mps, dx2_m, dv2_mps], dtype=float)
        if not np.all(np.isfinite(d)):
            raise ValueError(f"kick values must be finite, got dx1={dx1_m!r}, dx2={dx2_m!r}, "
                             f"dv1={dv1_mps!r}, dv2={dv2_mps!r}")
        self._state += d
        i = self._k % len(self._hs)
        self._hyr[i] = self._state[0] - self._state[2]
        self._hpr[i] = self._state[1] - self._state[3]

    def _delayed_lookup(self) -> tuple[float, int, float]:
        """(y(t_d), interval index j, θ) at the current time: t_d solves s(t_d) = s(t) − C."""
        hs = self._hs
        cap = len(hs)
        target = hs[self._k % cap] - self._params.cover_circumference_m
        yd, j = _delayed(target, self._j, hs, self._hyl, self._hyr, self._hpl, self._hpr, cap, self.dt)
        i0, i1 = j % cap, (j + 1) % cap
        return float(yd), int(j), float((target - hs[i0]) / (hs[i1] - hs[i0]))

    def current_delay_s(self) -> float:
        """The delay now, t − t_d [s]: C/v at constant speed; in transition for one revolution
        after a speed change (see the module docstring)."""
        _, j, theta = self._delayed_lookup()
        return (self._k - j - theta) * self.dt

    def delayed_displacement_m(self) -> float:
        """y(t_d) = x1 − x2 one revolution ago [m] (the imprint now in the nip)."""
        return self._delayed_lookup()[0]

    def current_sample(self) -> Samples:
        """The current state as a one-row Samples (force from the current delayed value)."""
        p = self._params
        hs = self._hs
        cap = len(hs)
        target = hs[self._k % cap] - p.cover_circumference_m
        yd, _ = _delayed(target, self._j, hs, self._hyl, self._hyr, self._hpl, self._hpr, cap, self.dt)
        rec = np.array([[*self._state, yd]])
        return _samples(np.array([self.time_s]), rec, p, self._pv)


def simulate(params: NipParameters, duration_s: float, kick_m: float = 1e-6,
             dt_s: float = DEFAULT_DT_S, record_every: int = 1, include_initial: bool = True) -> Samples:
    """Integrate from roll 1 displaced by ``kick_m`` [m] (constant past), for ``duration_s`` [s]."""
    integ = NipIntegrator(params, dt_s, initial=(kick_m, 0.0, 0.0, 0.0), record_every=record_every)
    first = integ.current_sample() if include_initial else None
    run = integ.advance(duration_s)
    if first is None:
        return run
    return Samples(*(np.concatenate([getattr(first, f), getattr(run, f)]) for f in Samples.__dataclass_fields__))


def sample_step(sample_period_s: float, max_step_s: float = DEFAULT_DT_S) -> tuple[float, int]:
    """(dt [s], steps per sample): the largest step ≤ ``max_step_s`` that divides the sample
    period (a record's samples then fall on the integrator's grid exactly)."""
    every = max(1, int(math.ceil(sample_period_s / max_step_s - 1e-9)))
    return sample_period_s / every, every


def simulate_sampled(params: NipParameters, sample_rate_Hz: float, n_samples: int, initial,
                     changes=(), max_step_s: float = DEFAULT_DT_S) -> tuple[Samples, NipParameters, list[str]]:
    """``n_samples`` samples at ``sample_rate_Hz`` from the state ``initial`` (x1, v1, x2, v2)
    held over the past revolution (sample 0 is that state), switching parameters at sample
    indices: ``changes`` = ``[(k, NipParameters)]`` in any order, each applied from sample k on
    (:meth:`NipIntegrator.set_parameters`). The run of a recording against the twin, and of
    the recording generator. Returns the samples, the parameters in force at the end, and a
    note per change that could not be applied (e.g. a step too coarse for the new delay),
    which is then skipped."""
    dt, every = sample_step(1.0 / sample_rate_Hz, max_step_s)
    integ = NipIntegrator(params, dt_s=dt, initial=initial, record_every=every)
    parts, notes = advance_with_changes(integ, sample_rate_Hz, n_samples, changes, done=1)
    return concatenate_samples(parts), integ.params, notes


def advance_with_changes(integ: NipIntegrator, sample_rate_Hz: float, n_samples: int, changes=(),
                         done: int = 0, t0_s: float = 0.0) -> tuple[list[Samples], list[str]]:
    """Advance ``integ`` (its ``record_every`` steps a sample) from sample ``done`` to sample
    ``n_samples``, switching parameters at sample indices: ``changes`` = ``[(k, NipParameters)]``
    in any order, each applied from sample k on (clipped to [done, n_samples]). Returns the
    recorded parts (``done == 1``: the current sample first, as sample 0) and a note per change
    that could not be applied (its time ``t0_s + k / sample_rate_Hz``), which is then skipped."""
    parts, notes = ([integ.current_sample()] if done == 1 else []), []
    for k, q in sorted(changes, key=lambda c: c[0]) + [(n_samples, None)]:
        k = min(max(int(k), done), n_samples)
        if k > done:
            parts.append(integ.advance_steps((k - done) * integ.record_every))
            done = k
        if q is not None:
            try:
                integ.set_parameters(q)
            except ValueError as exc:
                notes.append(f"operating point at t = {t0_s + k / sample_rate_Hz:.3f} s not applied: {exc}")
    return parts, notes


def concatenate_samples(parts: list[Samples]) -> Samples:
    """One :class:`Samples` of consecutive parts."""
    return Samples(*(np.concatenate([getattr(p, f) for p in parts]) for f in Samples.__dataclass_fields__))


@jit
def _wrap(i, cap):
    """i mod cap for 0 <= i <= cap."""
    return 0 if i == cap else i


@jit
def _ensemble_member(z0, pv, m, phi, cap, n_steps, record_every, dt, rec):
    """One member of :func:`simulate_ensemble` as a scalar loop (the "numba" back end).

    Same arithmetic as the vectorised numpy loop, element by element: ring buffer of
    capacity ``cap``, delayed lookup at the fixed offset τ = (m + φ) dt, starting from the
    state z0 = (x1, v1, x2, v2) held over the past. Writes (x1, v1, x2, v2, y(t − τ)) at
    t = 0 and every ``record_every``-th step into ``rec``.
    """
    hy = np.full(cap, z0[0] - z0[2])
    hp = np.full(cap, z0[1] - z0[3])
    # Interpolation offsets at the stage times t_k + c dt, c = 0, 1/2, 1 (as in the numpy loop).
    off0 = 0.0 - phi
    offh = 0.5 - phi
    off1 = 1.0 - phi
    fl0, flh, fl1 = math.floor(off0), math.floor(offh), math.floor(off1)
    th0, thh, th1 = off0 - fl0, offh - flh, off1 - fl1
    sh0, shh, sh1 = int(fl0) - m, int(flh) - m, int(fl1) - m
    x1, v1, x2, v2 = z0[0], z0[1], z0[2], z0[3]
    # Ring indices of the left interpolation points at step k: (k + sh) mod cap, advanced by
    # compare-and-wrap; the write index is (k + 1) mod cap.
    l0, lh, l1 = sh0 % cap, shh % cap, sh1 % cap
    rec[0, 0], rec[0, 1], rec[0, 2], rec[0, 3] = x1, v1, x2, v2
    rec[0, 4] = _hermite(hy[l0], hp[l0], hy[_wrap(l0 + 1, cap)], hp[_wrap(l0 + 1, cap)], th0, dt)
    w = 0
    r = 1
    countdown = record_every
    for k in range(n_steps):
        n0, nh, n1 = _wrap(l0 + 1, cap), _wrap(lh + 1, cap), _wrap(l1 + 1, cap)
        yd0 = _hermite(hy[l0], hp[l0], hy[n0], hp[n0], th0, dt)
        ydh = _hermite(hy[lh], hp[lh], hy[nh], hp[nh], thh, dt)
        yd1 = _hermite(hy[l1], hp[l1], hy[n1], hp[n1], th1, dt)
        x1, v1, x2, v2 = rk4_step(x1, v1, x2, v2, yd0, ydh, yd1, dt, pv)
        l0, lh, l1 = n0, nh, n1
        w = _wrap(w + 1, cap)
        hy[w] = x1 - x2
        hp[w] = v1 - v2
        countdown -= 1
        if countdown == 0:
            countdown = record_every
            rec[r, 0], rec[r, 1], rec[r, 2], rec[r, 3] = x1, v1, x2, v2
            rec[r, 4] = yd1
            r += 1


@jit
def _ensemble_serial(z0, pvt, m, phi, cap, n_steps, record_every, dt, rec):
    for i in range(z0.shape[0]):
        _ensemble_member(z0[i], pvt[i], m[i], phi[i], cap, n_steps, record_every, dt, rec[i])


@_jit_parallel
def _ensemble_parallel(z0, pvt, m, phi, cap, n_steps, record_every, dt, rec):
    for i in _prange(z0.shape[0]):
        _ensemble_member(z0[i], pvt[i], m[i], phi[i], cap, n_steps, record_every, dt, rec[i])


def simulate_ensemble(params_list, duration_s: float, kick_m=1e-6, dt_s: float = DEFAULT_DT_S,
                      record_every: int = 1, backend: str = "auto", initial=None) -> Samples:
    """Integrate many parameter points at once.

    Each member starts from roll 1 displaced by ``kick_m`` (scalar or one per member) with a
    constant past and runs at constant parameters. ``initial`` (shape (4,) or (n_members, 4)),
    if given, replaces the kick: the state (x1 [m], v1 [m/s], x2 [m], v2 [m/s]) at t = 0, held
    over the past as :class:`NipIntegrator`'s ``past="constant"``. Returns Samples whose arrays have shape
    (n_members, n_samples), including t = 0. Uses the same RK4 and contact kernels as
    :class:`NipIntegrator`; the delayed lookup uses each member's fixed offset τ = (m + φ) dt.

    ``backend``: "numpy" — vectorised over the members, a Python loop over the steps (no
    compiler needed); "numba" — a compiled loop over members and steps (the same arithmetic
    element by element; pure Python, and slow, with ``NUMBA_DISABLE_JIT=1``);
    "numba-parallel" — the same with the members spread over the CPU cores (``numba.prange``);
    "auto" (default) — "numba" where numba is installed and enabled, else "numpy". The back
    ends agree to rounding (tests/test_integrator_paths.py states the tolerance).
    """
    if backend not in ENSEMBLE_BACKENDS:
        raise ValueError(f"backend = {backend!r} must be one of {', '.join(ENSEMBLE_BACKENDS)}")
    if backend == "auto":
        backend = "numba" if HAVE_NUMBA else "numpy"
    plist = list(params_list)
    n = len(plist)
    if n == 0:
        raise ValueError("params_list is empty")
    pv = np.stack([pack(p) for p in plist], axis=1)            # (NPARAM, n)
    tau = np.array([p.delay_s for p in plist])
    if np.any(dt_s > tau / 4):
        raise ValueError(f"dt_s = {dt_s:g} s is too coarse: must be <= min τ/4 = {tau.min() / 4:g} s")
    m = np.floor(tau / dt_s).astype(np.int64)
    phi = tau / dt_s - m
    n_steps = int(math.floor(duration_s / dt_s + 1e-9))
    cap = int(m.max()) + 3
    if initial is None:
        z0 = np.zeros((n, 4))
        z0[:, 0] = np.broadcast_to(np.asarray(kick_m, dtype=float), (n,))
    else:
        z0 = np.array(np.broadcast_to(np.asarray(initial, dtype=float), (n, 4)))
        if not np.all(np.isfinite(z0)):
            raise ValueError("initial states must be finite (x1, v1, x2, v2)")
    n_rec = n_steps // record_every + 1
    rec = np.empty((n, n_rec, 5))
    if backend == "numpy":
        _ensemble_numpy(pv, m, phi, cap, z0, n_steps, record_every, dt_s, rec)
    else:
        run = _ensemble_parallel if backend == "numba-parallel" else _ensemble_serial
        run(z0, np.ascontiguousarray(pv.T), m, phi, cap, n_steps,
            record_every, float(dt_s), rec)
    t = np.arange(n_rec) * record_every * dt_s
    # Per-member force etc. with each member's own parameters.
    parts = [_samples(t, rec[i], plist[i], pv[:, i]) for i in range(n)]
    return Samples(*(np.stack([getattr(s, f) for s in parts]) for f in Samples.__dataclass_fields__))


def _ensemble_numpy(pv, m, phi, cap, z0, n_steps, record_every, dt_s, rec):
    """The "numpy" back end: vectorised over the members, a Python loop over the steps."""
    n = pv.shape[1]
    x1, v1, x2, v2 = (z0[:, i].copy() for i in range(4))
    hy = np.repeat((x1 - x2)[:, None], cap, axis=1)            # ring buffer, row per member
    hp = np.repeat((v1 - v2)[:, None], cap, axis=1)
    rows = np.arange(n)

    def lookup(k, c):
        # y at t_k + c dt − τ = t_{k−m} + (c − φ) dt
        off = c - phi
        left = k - m + np.floor(off).astype(np.int64)
        theta = off - np.floor(off)
        i0, i1 = left % cap, (left + 1) % cap
        return _hermite(hy[rows, i0], hp[rows, i0], hy[rows, i1], hp[rows, i1], theta, dt_s)

    rec[:, 0] = np.stack([x1, v1, x2, v2, lookup(0, 0.0)], axis=1)
    r = 1
    for k in range(n_steps):
        yd0, ydh, yd1 = lookup(k, 0.0), lookup(k, 0.5), lookup(k, 1.0)
        x1, v1, x2, v2 = rk4_step(x1, v1, x2, v2, yd0, ydh, yd1, dt_s, pv)
        i = (k + 1) % cap
        hy[:, i] = x1 - x2
        hp[:, i] = v1 - v2
        if (k + 1) % record_every == 0:
            rec[:, r] = np.stack([x1, v1, x2, v2, yd1], axis=1)
            r += 1

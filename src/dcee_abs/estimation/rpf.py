"""The Regularized Particle Filter with MCMC move step (Algorithm 1) and
retrogressive resampling (Algorithm 2), assembled from replaceable parts.

Each :meth:`RegularizedParticleFilter.step` takes one measurement ``y_k`` and
the torque ``u_{k-1}`` applied since the last one:

0. predict the particles with ``u_{k-1}`` (eq. 10-11) and form the predicted
   uncertainty ``P`` of the front force tracking error (or take it from the
   controller, as DCEE does);
1. retrogressive resampling (Alg. 2): if the trigger fires, the parameters go
   back to prior draws and the weights to uniform;
2. weight by the likelihood of ``y_k`` (eq. 16); a missing or non-finite
   measurement is skipped and counted;
3. ``N_eff`` (eq. 18) against ``K_o n`` (eq. 19);
4. only if resampling: the weighted covariance ``S`` (eq. 22), resample
   (stratified), regularise (eq. 20) and accept each jitter by
   Metropolis-Hastings on the likelihood, inside the physical set.
"""

from __future__ import annotations

import math

from dataclasses import replace
from functools import cached_property

import numpy as np

from ..road.tyre import U_FLOOR
from ..vehicle.params import VehicleParams
from .health import EdgeMonitor, LostMonitor
from .likelihood import GaussianLikelihood
from .mcmc import MetropolisHastingsMove
from .model import DoubleCornerModel
from . import _kernels as kernels
from .particles import (COL, FIELDS, ParticleSet, effective_sample_size, take_rows,
                        weighted_covariance, weighted_mean, weighted_variance)
from .prior import PRIORS, MixturePrior, UniformPrior, force_keeps_sign, physical
from .regularisation import GaussianKernelRegulariser
from .resampling import StratifiedResampler
from .ring import RingHistory
from .retrogressive import TRIGGERS
from .threshold import AdaptiveThreshold


#: Retrogressive trigger used unless told otherwise.
DEFAULT_TRIGGER = "innovation"
#: Times a prior draw whose force turns forward is drawn again (``keep_force_sign``):
#: a prior with some such curves in its box keeps none after a few; one made of them
#: only keeps them (they are then simply unlikely, as the paper's are).
SIGN_REDRAWS = 50


class Posterior:
    """The filter's belief after a step.

    The summaries are computed when first read (a controller that needs only
    the weights or the mean does not pay for the spread and the extremes).

    Attributes
    ----------
    mean, std : ndarray (7,)
        Weighted mean and standard deviation of ``[U, omega_f, omega_r, B, C, D, E]``.
    minimum, maximum : ndarray (7,)
        Smallest and largest particle value of each field.
    n_eff : float
        Effective sample size after the update.
    weights : ndarray (n,)
        Normalised weights of the particles.
    particles : ParticleSet
        The particles themselves (the filter's own array: do not modify).
    """

    def __init__(self, values: np.ndarray, weights: np.ndarray, particles: ParticleSet,
                 n_eff: float | None = None) -> None:
        self._values = values            # this step's array: the filter makes a new one each step
        self.weights = weights
        self.particles = particles
        self.n_eff = effective_sample_size(weights) if n_eff is None else n_eff

    @cached_property
    def mean(self) -> np.ndarray:
        return weighted_mean(self._values, self.weights)

    @cached_property
    def _spread(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        d = self._values.shape[1]
        mean, std, lo, hi = np.empty(d), np.empty(d), np.empty(d), np.empty(d)
        kernels.summarise(self._values, self.weights, mean, std, lo, hi)
        return std, lo, hi

    @property
    def std(self) -> np.ndarray:
        return self._spread[0]

    @property
    def minimum(self) -> np.ndarray:
        return self._spread[1]

    @property
    def maximum(self) -> np.ndarray:
        return self._spread[2]

    def front_slip_std(self, R: float) -> float:
        """Weighted standard deviation of the front slip over the particles [-] (eq. 9,
        wheel radius ``R`` [m])."""
        return float(kernels.slip_spread(self._values, self.weights, float(R), U_FLOOR))

    def __getitem__(self, name: str) -> float:
        return float(self.mean[COL[name]])


#: Most particles a filter may have: each takes about 1 kB over a step (the state, its
#: prediction, the resampling copies and the jitter), so this is about 1 GB.
MAX_PARTICLES = 1_000_000


def check_particle_count(n) -> None:
    """Raise ``ValueError`` naming ``n`` unless it is an integer from 2 to
    :data:`MAX_PARTICLES` (a bool or a fraction is not a count)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 2 <= n <= MAX_PARTICLES:
        raise ValueError(f"particle count {n!r} must be an integer from 2 to {MAX_PARTICLES} "
                         "(about 1 kB of memory each)")


def _free_rolling_centre(y0: np.ndarray, R: float) -> np.ndarray:
    """``y0`` = [U, omega_f, omega_r] with missing components from ``omega R = U``."""
    out = np.array(y0, dtype=float)
    if out.shape != (3,):
        raise ValueError(f"the first measurement {y0!r} must be [U, omega_f, omega_r]")
    speeds = [v for v in (out[0], out[2] * R, out[1] * R) if math.isfinite(v)]
    if not speeds:
        raise ValueError(f"the first measurement {y0} has no finite speed to centre the prior on")
    U = speeds[0]
    for i, value in enumerate((U, U / R, U / R)):
        if not math.isfinite(out[i]):
            out[i] = value
    return out


def check_start_widen(value) -> tuple[int, float]:
    """``start_widen`` checked: ``(n, T)`` with an integer ``n >= 2`` and ``T > 0`` [s]."""
    try:
        n, T = value
        ok = (not isinstance(n, bool) and int(n) == n and n >= 2
              and float(T) > 0 and math.isfinite(float(T)))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"start_widen {value!r} must be (resets >= 2, seconds > 0) or None")
    return int(n), float(T)


class RegularizedParticleFilter:
    """Joint estimation of ``[U, omega_f, omega_r]`` and ``[B, C, D, E]``.

    Parameters
    ----------
    vehicle : VehicleParams
        The filter's model of the car.
    n : int
        Number of particles.
    dt : float
        Control period [s].
    model, prior, likelihood, resampler, threshold, regulariser, move
        The parts; defaults are the paper's.  ``regulariser="none"`` or
        ``move="none"`` leaves that part out (a plain resampling filter).
    support : {"prior", "physical"}
        Where moved parameters may go: inside the prior's box (default; the MH
        target is likelihood times prior, and the prior is zero outside it; a
        :class:`~dcee_abs.estimation.prior.MixturePrior`'s density enters the
        acceptance, a uniform prior's is flat), or
        anywhere physical (``B, D > 0``, ``0 < C <= 2``), which lets the
        regularisation's artificial dynamics carry the parameters beyond the
        prior, as the paper's Remark 4 suggests.
    trigger : str, object or None
        Retrogressive-resampling trigger: ``"innovation"`` (default, chosen by the
        study in ``docs/estimator.md``), ``"peak-force"`` (the paper's Alg. 2
        test), a trigger object, or None to switch retrogressive resampling off.
    health : LostMonitor, optional
        Says when the filter is lost (:class:`~dcee_abs.estimation.health.LostMonitor`;
        diagnostics ``best_sigma`` and ``lost``).
    edge : EdgeMonitor, optional
        With a ``wide_prior`` and while the low-friction prior is the one in use:
        once the monitor says the belief has been held at that prior's stiff, sharp
        corner (:class:`~dcee_abs.estimation.health.EdgeMonitor`), the wide prior is
        taken at the next measurement, as if lost.  None (default): off.
    wide_prior : UniformPrior or MixturePrior, optional
        What to do when lost: with a wider prior given, the first time the
        monitor declares the filter lost, the parameter particles are drawn
        again from it (as a retrogressive reset, states kept) and it becomes the
        prior for the rest of the run (its box the support of the moves, and
        the source of later retrogressive draws).  The tyre is then outside the
        first prior, and the filter looks for it where the world is
        (:data:`~dcee_abs.estimation.prior.WORLD_PRIOR`).  None (default): the
        monitor only watches.  Diagnostic ``widened`` (0/1).
    low_friction_prior : UniformPrior or MixturePrior, optional
        A prior reaching low friction at any stiffness
        (:data:`~dcee_abs.estimation.prior.LOW_FRICTION_PRIOR`), taken once the
        filter's own estimate of ``D`` has stayed below ``low_friction_D`` for
        ``low_friction_time``: the parameter particles are drawn again from it
        (a retrogressive reset, states kept) and it becomes the prior, as the
        wide prior does when lost (which still takes over if the filter is lost
        later).  Only from the first prior, once a run.  None (default): off.
        Diagnostic ``low_friction`` (0/1).
    low_friction_D : float
        Estimated ``D`` under which the low-friction prior is taken [-].
    low_friction_time : float
        How long the estimate must stay under it [s].
    gate : float or None
        Innovation gate [standard deviations]: a measured component further
        than ``gate`` from the particles' prediction, in units of its own
        predictive spread (prediction spread and sensor noise together), is an
        outlier and is left out of this update (a spike, a glitch); counted in
        the diagnostic ``rejected``.  At most ``gate_run`` samples in a row of
        one component are rejected: an innovation that persists is the world
        changing (a new road, a wrong tyre), which the filter must take in, not
        a glitch.  None: no gate.
    gate_run : int
        Longest run of rejected samples of one component [-].
    ring : RingHistory, optional
        Each particle's recent wheel speeds, to weigh toothed-ring readings as
        the particle's own means over their tooth intervals (``step``'s
        ``windows``; :mod:`~dcee_abs.estimation.ring`).  None (default): every
        reading is compared with the speeds now.
    widen_resets : int or None
        With a ``wide_prior``: this many retrogressive resets within
        ``widen_window`` take it, as being lost does (0.9.10): no belief the
        prior holds lasts, so the road is outside it (on the paper's roads at
        most one reset comes in any second; on the sharpest world curves, C
        above 1.8, up to ten).  The switch to the low-friction prior is not
        counted, and the count starts again under it.  None: off.
    widen_window : float
        The time those resets must come within [s].
    start_widen : (int, float) or None
        ``(n, T)``: with a ``wide_prior``, within the first ``T`` seconds after the
        filter starts (:meth:`reset`: the first measurement, or a restart, as DCEE's
        fault handling makes when it finds a bias) already ``n`` retrogressive resets
        take it (``n`` >= 2; ``widen_resets``
        counting them as it does).  At the start the first prior has only just
        been drawn; one that cannot hold the curve at all (the paper's box and a
        curve with C near 2, peaking at a slip of 0.025) is reset four or five
        times in 0.4 s before ``widen_resets`` takes the wide prior, while on the
        paper's roads no two resets come that early (0.9.25, ``docs/robustness.md``).
        A road that changes later is not the start.  Not while the first prior's
        belief has a low D and the ``low_friction_prior`` is about to be taken
        (``low_friction_time``): on a low-grip broad curve the world box taken
        first lengthened the stop.  None (default): off.
    settled_regulariser : GaussianKernelRegulariser or None
        The regulariser of a settled belief: used in place of ``regulariser``
        once ``settle_time`` has passed since the start, the last retrogressive
        reset (requested, triggered or a prior taken) and the last update at which
        the filter was lost (0.9.14: a jitter floor on D large enough to follow a
        new road biases the belief of a steady one, ``docs/robustness.md``).
        None (default): ``regulariser`` always.  Diagnostic ``settled`` (0/1).
    settle_time : float
        That time [s].
    keep_force_sign : bool
        Only tyre curves whose force brakes at every slip up to a locked wheel
        (:func:`~dcee_abs.estimation.prior.force_keeps_sign`; every ``E <= 1``
        passes): prior draws that turn to a forward force are drawn again (up to
        :data:`SIGN_REDRAWS` times) and moves may not go there.  Such a curve
        explains a wheel that falls fast past a sharp peak, but then predicts it
        falling on with no brake torque at all while the measured wheel spins up
        (0.9.17, ``docs/robustness.md``).  False (default): the paper's filter,
        whose prior reaches ``E = 2``.
    """

    name = "rpf"
    diagnostic_fields = ("n_eff", "K_o", "resampled", "acceptance", "P", "reset", "resets",
                         "missing", "best_sigma", "lost", "widened", "low_friction",
                         "rejected", "settled")

    def __init__(self, vehicle: VehicleParams | None = None, n: int = 1000, *, dt: float = 1e-3,
                 model: DoubleCornerModel | None = None,
                 prior: UniformPrior | MixturePrior | None = None,
                 likelihood: GaussianLikelihood | None = None, resampler=None, threshold=None,
                 regulariser=None, move=None, trigger=DEFAULT_TRIGGER,
                 support: str = "prior", health: LostMonitor | None = None,
                 edge: EdgeMonitor | None = None,
                 wide_prior: UniformPrior | MixturePrior | None = None,
                 low_friction_prior: UniformPrior | MixturePrior | None = None,
                 low_friction_D: float = 0.45, low_friction_time: float = 0.1,
                 gate: float | None = 6.0, gate_run: int = 3,
                 ring: RingHistory | None = None,
                 widen_resets: int | None = 4, widen_window: float = 1.0,
                 start_widen: tuple[int, float] | None = None,
                 settled_regulariser=None, settle_time: float = 0.5,
                 keep_force_sign: bool = False) -> None:
        check_particle_count(n)
        if not (settle_time >= 0 and math.isfinite(settle_time)):
            raise ValueError(f"settle_time {settle_time!r} s must be >= 0 and finite")
        if gate is not None and not gate > 0:
            raise ValueError(f"gate {gate!r} must be > 0 standard deviations or None")
        if isinstance(gate_run, bool) or int(gate_run) != gate_run or gate_run < 1:
            raise ValueError(f"gate_run {gate_run!r} must be an integer >= 1")
        self.gate = None if gate is None else float(gate)
        self.gate_run = int(gate_run)
        vehicle = vehicle or VehicleParams()
        self.n = int(n)
        self.model = model or DoubleCornerModel(vehicle, dt=dt)
        self._R = getattr(getattr(self.model, "vehicle", None), "R", vehicle.R)   # wheel radius [m]
        self.prior = prior or UniformPrior()
        self.likelihood = likelihood or GaussianLikelihood()
        self._sheet_variance = np.asarray(self.likelihood.variance, dtype=float)
        self.resampler = resampler or StratifiedResampler()
        self.threshold = threshold or AdaptiveThreshold()
        self.regulariser = (None if regulariser == "none"
                            else regulariser or GaussianKernelRegulariser())
        self.settled_regulariser = settled_regulariser
        self._settle_steps = round(settle_time / dt)            # updates
        self.move = None if move == "none" else move or MetropolisHastingsMove()
        if support not in ("prior", "physical"):
            raise ValueError(f"support {support!r} must be 'prior' or 'physical'")
        self.support = support
        self.keep_force_sign = bool(keep_force_sign)
        if isinstance(trigger, str):
            if trigger not in TRIGGERS:
                raise ValueError(f"unknown retrogressive trigger {trigger!r}: choose from "
                                 f"{', '.join(TRIGGERS)} or None")
            trigger = TRIGGERS[trigger]()
        self.trigger = trigger
        self.health = health or LostMonitor()
        if edge is not None and not isinstance(edge, EdgeMonitor):
            raise ValueError(f"edge {edge!r} must be an EdgeMonitor or None")
        self.edge = edge
        if wide_prior is not None and not isinstance(wide_prior, PRIORS):
            raise ValueError(f"wide_prior {wide_prior!r} must be a UniformPrior or MixturePrior")
        self.wide_prior = wide_prior
        if low_friction_prior is not None and not isinstance(low_friction_prior, PRIORS):
            raise ValueError(f"low_friction_prior {low_friction_prior!r} must be a UniformPrior "
                             "or MixturePrior")
        if not (low_friction_D > 0 and low_friction_time > 0 and math.isfinite(low_friction_time)):
            raise ValueError(f"low_friction_D {low_friction_D!r} and low_friction_time "
                             f"{low_friction_time!r} s must be > 0 and finite")
        self.low_friction_prior = low_friction_prior
        self.low_friction_D = float(low_friction_D)
        self._low_run = max(1, round(low_friction_time / dt))   # updates in a row
        if widen_resets is not None and (isinstance(widen_resets, bool) or
                                         int(widen_resets) != widen_resets or widen_resets < 2):
            raise ValueError(f"widen_resets {widen_resets!r} must be an integer >= 2 or None")
        if not (widen_window > 0 and math.isfinite(widen_window)):
            raise ValueError(f"widen_window {widen_window!r} s must be > 0 and finite")
        self.widen_resets = None if widen_resets is None else int(widen_resets)
        self._reset_span = max(1, round(widen_window / dt))     # updates
        self.start_widen = None if start_widen is None else check_start_widen(start_widen)
        self._start_span = (0 if start_widen is None
                            else max(1, round(self.start_widen[1] / dt)))   # updates
        self._active_prior = self.prior
        self.particles: ParticleSet | None = None
        self._post: Posterior | None = None
        self._w: np.ndarray | None = None          # normalised weights of the last update
        self._reset_requested = False
        self._rng: np.random.Generator | None = None
        self._diag = dict.fromkeys(self.diagnostic_fields, 0.0)
        self._resets = 0
        self._missing = 0
        self._scale = None                         # this measurement's variance scale
        self.ring = ring
        self._obs = None                           # what the particles predict the sensors read

    @property
    def diagnostics(self) -> dict[str, float]:
        """Last step's record: ``n_eff`` (after the update, before any resampling), ``K_o``, ``resampled`` (0/1), ``acceptance``
        (MH acceptance rate, NaN-free: 0 when no move), ``P`` [N^2], ``reset`` (0/1),
        cumulative ``resets`` and ``missing`` measurements, ``best_sigma`` (the best
        particle's distance from the measurement in standard deviations) and
        ``lost`` (0/1; :class:`~dcee_abs.estimation.health.LostMonitor`), ``widened`` and
        ``low_friction`` (0/1: the wide or the low-friction prior is the prior now) and
        ``settled`` (0/1: the settled regulariser is the one in use)."""
        return self._diag

    # ------------------------------------------------------------------ run
    def reset(self, y0: np.ndarray, rng: np.random.Generator) -> Posterior:
        """Draw the prior around the first measurement and weight it by ``y0``.

        A missing component of ``y0`` (NaN) is centred on the others through
        free rolling, ``omega R = U`` (a car without a body-speed sensor starts
        from its rolling rear wheels); at least one speed must be measured.
        """
        self._rng = rng
        self._scale = None
        self._resets = 0
        self._reset_requested = False
        self._active_prior = self.prior
        self._widen = False
        self._k = 0                                # updates since the first measurement
        self._since_reset = 0                      # updates since the start or a reset
        self._reset_at: list[int] = []             # updates at which the last resets came
        self._low = False
        self._low_for = 0                          # updates in a row with E[D] below the line
        self._missing = 0
        self._rejected = 0
        self._rejected_run = np.zeros(3, dtype=int)
        self.health.reset()
        if self.edge is not None:
            self.edge.reset()
        if self.trigger is not None:
            self.trigger.reset()
        y0 = np.asarray(y0, dtype=float)
        centre = _free_rolling_centre(y0, self._R)
        self.particles = ParticleSet.uniform(self.prior.sample(centre, self.n, rng))
        self._redraw_reversing(self.particles.values[:, 3:], self.prior)
        self._obs = None
        if self.ring is not None:
            self.ring.reset(self.particles.values)
        return self._update(y0, P=float("nan"), reset=False)

    def step(self, y: np.ndarray, u_prev: float, P: float | None = None,
             variance_scale=None, u_rear: float = 0.0, windows=None) -> Posterior:
        """One measurement ``y`` = [U, omega_f, omega_r] after torque ``u_prev`` [N m].

        Parameters
        ----------
        y : ndarray (3,)
            Measurement; missing (NaN) components are not used.
        u_prev : float
            Brake torque per front wheel applied since the last step [N m].
        P : float, optional
            Predicted force-tracking-error variance ``P_{k|k-1}`` [N^2] for the
            retrogressive trigger; computed from the particles when not given.
        variance_scale : sequence of 3 floats, optional
            This measurement's noise variances as multiples of the likelihood's
            (a toothed ring's old reading is less sure than a fresh one:
            :class:`~dcee_abs.control.signals.RingReadingVariance`) [-]; in the
            gate, the weights and the move.
        u_rear : float
            Brake torque per rear wheel applied since the last step [N m] (0: the
            paper's front-only braking).
        windows : sequence of 3, optional
            With a ring history (``ring``): per measurement, the
            :class:`~dcee_abs.estimation.ring.RingWindow` a toothed ring's reading
            averages, or None for a reading of the speed now; each particle is then
            weighed by its own mean over that window.
        """
        self._scale = (None if variance_scale is None
                       else np.maximum(np.asarray(variance_scale, dtype=float), 1e-12))
        ps = self.particles
        # (a model of one's own that knows no rear brake still serves front-only braking)
        ps.values = (self.model.predict(ps.values, u_prev, self._rng) if u_rear == 0.0 else
                     self.model.predict(ps.values, u_prev, self._rng, u_rear=u_rear))
        self._obs = None
        if self.ring is not None:
            self.ring.push(ps.values)
            if windows is not None:
                self._obs = self.ring.observed(ps.values, np.asarray(y, dtype=float), windows)
        # (the predicted states' mean and covariance, for the gate and the trigger)
        moments = self._state_moments() if self.gate is not None else None
        y = self._gated(np.asarray(y, dtype=float), moments)
        if P is None and getattr(self.trigger, "needs_P", False):
            P = self.tracking_error_variance(ps.values, self._w)
        reset = self._reset_requested
        self._reset_requested = False
        switched = False
        if self._widen and self._active_prior is not self.wide_prior:
            self._active_prior = self.wide_prior       # lost: look where the world is
            self.health.reset()
            reset = True
        elif self._low and self._active_prior is self.prior:
            self._active_prior = self.low_friction_prior   # low grip: look where stiff tyres are
            self._reset_at.clear()                     # (the new prior's resets count anew)
            reset = switched = True
        if not reset and self.trigger is not None:
            reset = self.trigger.fires(
                P, values=self._observed(), weights=self._w, y=np.asarray(y, dtype=float),
                variance=self._variance(),
                **({"moments": moments} if getattr(self.trigger, "takes_moments", False) else {}))
        self._k += 1
        self._since_reset = 0 if reset else self._since_reset + 1
        if reset and not switched:
            self._count_reset()
        if reset:
            ps.values[:, 3:] = self._active_prior.sample_params(self.n, self._rng)
            self._redraw_reversing(ps.values[:, 3:], self._active_prior)
            ps.log_weights[:] = 0.0
            self._w = np.full(self.n, 1.0 / self.n)
            self._resets += 1
        return self._update(np.asarray(y, dtype=float), P=P, reset=reset)

    def _count_reset(self) -> None:
        """Take the wide prior (at the next update) once ``widen_resets`` resets have
        come within ``widen_window``, or ``start_widen``'s count within its first
        seconds: no belief the prior holds lasts, so the road is outside it."""
        if self.widen_resets is None or self.wide_prior is None:
            return
        self._reset_at = [k for k in self._reset_at if self._k - k < self._reset_span]
        self._reset_at.append(self._k)
        need = self.widen_resets
        # (not while the low-friction prior's count runs: that prior is the one to come)
        waiting = self._active_prior is self.prior and self._low_for > 0
        if self.start_widen is not None and self._k < self._start_span and not waiting:
            need = min(need, self.start_widen[0])
        if len(self._reset_at) >= need and self._active_prior is not self.wide_prior:
            self._widen = True

    def request_reset(self) -> None:
        """Ask for retrogressive resampling (Alg. 2) at the next measurement.

        For a controller that has its own evidence that the tyre has changed
        (DCEE's persistent force gap); the filter's trigger is then not consulted.
        """
        self._reset_requested = True

    def request_widen(self) -> None:
        """Take the wide prior at the next measurement, as if lost (no-op without one).

        For a controller with its own evidence that the tyre is outside the
        first prior: DCEE's lock guard released the wheel and, as it spun up,
        saw the tyre's peak where the filter did not believe it to be.
        """
        self._widen = self.wide_prior is not None

    def _state_moments(self) -> tuple[np.ndarray, np.ndarray]:
        """Weighted mean ``(3,)`` and covariance ``(3, 3)`` of what the particles
        predict the sensors read (eq. 22)."""
        mean, cov = np.empty(3), np.empty((3, 3))
        kernels.state_moments(self._observed(), self._w, mean, cov)
        return mean, cov

    def _gated(self, y: np.ndarray, moments) -> np.ndarray:
        """``y`` with its outlying components made missing (the innovation gate), given
        the predicted readings' :meth:`_state_moments`."""
        if self.gate is None:
            return y
        z = np.empty(3)
        kernels.component_innovations(moments[0], moments[1], y, self._variance(), z)
        out = y
        for j in range(3):
            if abs(z[j]) > self.gate and self._rejected_run[j] < self.gate_run:
                if out is y:
                    out = y.copy()
                out[j] = np.nan
                self._rejected_run[j] += 1
                self._rejected += 1
            elif abs(z[j]) <= self.gate:         # (false for NaN: a missing sample)
                self._rejected_run[j] = 0
        return out

    def _observed(self) -> np.ndarray:
        """What each particle predicts the sensors read: its states, or with ring
        windows its wheels' means over them."""
        return self.particles.values if self._obs is None else self._obs

    def _variance(self) -> np.ndarray:
        """This measurement's noise variances [m^2/s^2, rad^2/s^2, rad^2/s^2]."""
        v = np.asarray(self.likelihood.variance, dtype=float)
        return v if self._scale is None else v * self._scale

    def widen_noise(self, scale) -> None:
        """Take the measurement noise variances as ``scale`` (3 factors >= 1) times the
        likelihood's first ones, from the next step: the sensors are noisier than
        their data sheet (a sensor monitor measured it)."""
        scale = np.maximum(np.asarray(scale, dtype=float), 1.0)
        self.likelihood = replace(self.likelihood, variance=tuple(
            float(v) for v in self._sheet_variance * scale))

    def tracking_error_variance(self, values: np.ndarray, weights: np.ndarray) -> float:
        """Weighted ``Var(F - F*)`` of the particles' front force and peak [N^2]."""
        F, F_star = self.model.braking_force_and_peak(values)
        return float(weighted_variance(F - F_star, weights)[0])

    # -------------------------------------------------------------- update
    def _update(self, y: np.ndarray, P: float, reset: bool) -> Posterior:
        ps = self.particles
        usable = self.likelihood.usable(y)
        resampled, acceptance = False, 0.0
        w = np.empty(self.n)
        if usable.any():
            loglik = self.likelihood.log_likelihood(self._observed()[:, :3], y, self._scale)
            if self.health.update(float(loglik.max()), int(usable.sum())):
                self._widen = self.wide_prior is not None
            if self.health.lost:
                self._since_reset = 0              # (lost: the belief is not settled)
            n_eff = kernels.reweight(ps.log_weights, loglik, w)
            mean_D = self._mean_D_watching_the_edge(w)
            K_o = self.threshold.gain(mean_D)          # eq. (19)
            if self.low_friction_prior is not None and self._active_prior is self.prior:
                self._low_for = self._low_for + 1 if mean_D < self.low_friction_D else 0
                self._low = self._low_for >= self._low_run
            if n_eff <= K_o * self.n:
                acceptance = self._resample_move(y, w, loglik)
                resampled = True
                w = np.full(self.n, 1.0 / self.n)
        else:
            self._missing += 1
            n_eff = kernels.reweight(ps.log_weights, np.zeros(self.n), w)
            K_o = self.threshold.gain(self._mean_D(w))
        self._w = w
        post = self._post = Posterior(self.particles.values, w, self.particles,
                                      None if resampled else n_eff)
        self._diag = {"n_eff": n_eff, "K_o": K_o, "resampled": float(resampled),
                      "acceptance": acceptance, "P": 0.0 if P is None or P != P else P,
                      "reset": float(reset), "resets": float(self._resets),
                      "missing": float(self._missing),
                      "best_sigma": self.health.best_sigma, "lost": float(self.health.lost),
                      "widened": float(self._active_prior is self.wide_prior),
                      "low_friction": float(self._active_prior is self.low_friction_prior),
                      "rejected": float(self._rejected),
                      "settled": float(self._settled())}
        return post

    def _settled(self) -> bool:
        """A settled regulariser is given and ``settle_time`` has passed since the
        start, the last reset and the last update at which the filter was lost."""
        return self.settled_regulariser is not None and self._since_reset >= self._settle_steps

    def _regulariser_now(self):
        return self.settled_regulariser if self._settled() else self.regulariser

    def _mean_D_watching_the_edge(self, w: np.ndarray) -> float:
        """``E[D]`` under the weights ``w``; with an edge monitor, under the low-friction
        prior, the mean ``B, C, D`` in one pass, fed to it: held at that prior's sharp
        corner, the wide prior is taken at the next measurement."""
        if (self.edge is None or self.wide_prior is None or self.low_friction_prior is None
                or self._active_prior is not self.low_friction_prior):
            return self._mean_D(w)
        m = np.zeros(3)
        kernels.weighted_mean_into(self.particles.values, w, m, COL["B"])
        if self.edge.update(m[0], m[1], m[2]):
            self._widen = True
        return float(m[2])

    def _mean_D(self, w: np.ndarray) -> float:
        """``E[D]`` under the weights ``w`` (eq. 17 on the D column)."""
        out = np.zeros(1)
        kernels.weighted_mean_into(self.particles.values, w, out, COL["D"])
        return float(out[0])

    def _resample_move(self, y: np.ndarray, w: np.ndarray, loglik: np.ndarray) -> float:
        ps = self.particles
        regulariser = self._regulariser_now()
        S = weighted_covariance(ps.values, w) if regulariser is not None else None
        idx = self.resampler.resample(w, self._rng)
        values = take_rows(ps.values, idx)
        ps.log_weights = np.zeros(self.n)
        ring = self.ring
        # (with ring windows a particle's reading is its past's mean, which a jitter of
        # its speeds now moves by as much)
        offset = None if self._obs is None else self._obs[idx] - values[:, :3]
        if ring is not None:
            ring.take(idx)
        if regulariser is None:
            ps.values = values
            self._obs = None
            return 0.0
        proposals = regulariser.regularise(values, S, self._rng)
        allowed = self._allowed
        if self.move is None:
            keep = allowed(proposals)
            ps.values = np.ascontiguousarray(np.where(keep[:, None], proposals, values))
            accepted = keep
        else:
            density = getattr(self._active_prior, "log_density", None)  # (a uniform one: flat)

            def log_target(x):
                seen = x[:, :3] if offset is None else x[:, :3] + offset
                out = self.likelihood.log_likelihood(seen, y, self._scale)
                return out if density is None else out + density(x)

            # The resampled particles' own likelihood is their parents' (same states).
            current = loglik[idx] if density is None else loglik[idx] + density(values)
            ps.values, accepted = self.move.move(values, proposals, log_target, self._rng,
                                                 log_target_current=current, allowed=allowed)
        if ring is not None:
            ring.shift(ps.values[:, 1:3] - values[:, 1:3])
        self._obs = None
        return np.count_nonzero(accepted) / accepted.size

    def _redraw_reversing(self, params: np.ndarray, prior) -> None:
        """With ``keep_force_sign``, draw the rows of ``params`` (a view of the particles'
        ``[B, C, D, E]``) whose force turns forward again from ``prior``, in place."""
        if not self.keep_force_sign:
            return
        for _ in range(SIGN_REDRAWS):
            bad = ~force_keeps_sign(params)
            if not bad.any():
                return
            params[bad] = prior.sample_params(int(bad.sum()), self._rng)

    def _allowed(self, values: np.ndarray) -> np.ndarray:
        inside = physical(values, self.keep_force_sign)
        if self.support == "prior":
            return self._active_prior.contains(values) & inside
        return inside

    def posterior(self) -> Posterior:
        """The current belief (mean, spread, extremes, N_eff, particles), as of the last step."""
        return self._post



__all__ = ["RegularizedParticleFilter", "Posterior", "FIELDS"]

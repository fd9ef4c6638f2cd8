"""Forward simulation of sit-to-stand trials under a torque-limited tracking controller.

The three-link model (feet fixed) follows an optimised motion with a joint-space controller:
feed-forward moments from inverse dynamics of the (time-scaled) reference plus proportional-
derivative feedback and an ankle balance term on the CoM error (an ankle strategy; without it the
joint PD is weaker than gravity's toppling stiffness m g h and a standing subject falls slowly
backwards), optionally with a postural-response latency (``ControllerGains.com_delay``),
saturated at the subject's strength limits. A cable pull at the waist
(Holmes et al. 2020 App. A) perturbs it. Outcomes come from the simulation itself:

* step: after seat-off the feet could no longer stay put. The foot's static-equilibrium errors
  of Norman-Gerum & McPhee eqs. 8-10 are turned into the moment the ground could not supply
  (``N`` times the centre of pressure's excursion beyond the ball of the foot or the heel) and the
  friction it could not supply (slip); their leaky time integrals are the angular and linear
  momentum the body would gain by tipping or sliding. Brief excursions are rocking onto the toes
  or heels (a success, Holmes §2.1.3); when the integral passes a threshold the subject steps.
  The subject reacts to the loss ``reaction_time`` later (see below); the toe then moves and
  the STEP event is stamped when the toe marker has moved 0.0762 m (Holmes §2.1.3),
  ``step_delay`` after the step starts;
* sit: a subject who cannot bring the CoM over the feet while the hip is still low
  (``sit_back_height`` above its seated height) gives up the rise: either the feet lost
  equilibrium backwards (the heel impulse), or the extrapolated CoM ``x + v_x/omega0``
  (omega0 = sqrt(g/h), Hof et al. 2005) is behind the heels with the CoM moving back, so no ankle
  moment within the foot's support can stop it. Until the reaction time has passed the
  controller keeps tracking the rise (torque-limited); then its reference slows to a halt and
  reverses over ``reverse_time`` and runs back to the seat, and the body really sits down, so
  the descent, and the SIT stamp, come from the dynamics. The outcome is a sit when, after seat-off, the
  subject comes back onto the seat (or gave up the rise); the SIT event is the ground-truth
  rule of Holmes §2.1.3: the CoM moves back towards the seat (v_x < 0 and v_y < 0);
* the earlier wins. Trials of one body run as one vectorised batch (:class:`TrialStepper`).

Reaction time. The loss of balance is a mechanical condition; changing the plan (stepping, or
giving up the rise) is a voluntary response that starts only a reaction time later. Automatic
postural responses to a support perturbation begin about 0.1 s after it (EMG onsets 90-100 ms,
Horak & Nashner 1986); a changed motor plan needs at least a simple reaction time, about
0.2 s for young adults (Luce 1986, ch. 2), and compensatory steps leave the floor some
0.25-0.35 s after a perturbation (Maki & McIlroy 1997). ``OutcomeRules.reaction_time`` is the
median; a trial may draw its own (``TrialSpec.reaction_time``, the session plan draws it
log-normally), which spreads the failure onsets as in Holmes's trials.

References
----------
Holmes P.D. et al. (2020) R. Soc. Open Sci. 7:191410, §2.1.1, §2.1.3, Appendix A.
Norman-Gerum V., McPhee J. J. Biomech. Eng., Appendix eqs. 8-10.
Hof A.L., Gazendam M.G.J., Sinke W.E. (2005) The condition for dynamic stability. J. Biomech. 38:1-8.
Horak F.B., Nashner L.M. (1986) Central programming of postural movements: adaptation to altered
support-surface configurations. J. Neurophysiol. 55:1369-1381.
Luce R.D. (1986) Response Times. Oxford University Press, ch. 2 (simple reaction times).
Maki B.E., McIlroy W.E. (1997) The role of limb movements in maintaining upright stance: the
"change-in-support" strategy. Phys. Ther. 77:488-507.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sts_monitor.core.synth import motion as mot
from sts_monitor.core.synth import three_link_model as tlm
from sts_monitor.core.rig.cable_pull import CablePull
from sts_monitor.errors import StsMonitorError

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

FRAME_RATE = 480.0
#: Integration steps per 480 Hz frame (960 Hz semi-implicit Euler): against 4 substeps, joint angles of
#: nominal and pulled trials differ by < 3e-4 rad and every outcome and event is the same.
SUBSTEPS = 2
STEP_DISTANCE = 0.0762  # Holmes §2.1.3 [m]


class TrialSimulationError(StsMonitorError):
    """A trial specification that cannot be simulated."""


@dataclass(frozen=True)
class ControllerGains:
    """Joint PD gains per kg of body mass on ``[ankle, knee, hip]``."""

    kp: tuple[float, float, float] = (7.0, 6.0, 5.0)  # [N m/rad/kg]
    kd: tuple[float, float, float] = (0.7, 0.6, 0.5)  # [N m s/rad/kg]
    #: ankle balance term: ankle moment += m g (com_kp (x - x_ref) + com_kd (v_x - v_x,ref)).
    #: com_kp > 1 adds a stiffness above gravity's m g h about the ankle (quiet standing is
    #: stable); com_kd [s] damps the CoM sway.
    com_kp: float = 1.5  # [-]
    com_kd: float = 0.45  # [s]
    #: optional sensorimotor latency of the ankle balance term (it then acts on the CoM error of
    #: this long ago; automatic postural responses start ~0.1 s after a perturbation, Horak &
    #: Nashner 1986). Default 0: the term stands for intrinsic ankle stiffness and reflexes as
    #: well. Measured (seed 4, 3 subjects): 0.1 s with the thresholds raised to keep the failure
    #: rates lengthened pull->SIT to 0.58-0.62 s and pull->STEP to 0.62-0.68 s, further from
    #: Holmes (0.47-0.52 / 0.54-0.67 s) than with no latency, and did not make QS sit more [s]
    com_delay: float = 0.0


@dataclass(frozen=True)
class OutcomeRules:
    """Thresholds of the outcome detection.

    Tuned (``sts-monitor simulate --seed 4 --subjects 3``, nominal cache v6) so that failure rates
    per force level approach Holmes Table 3 (low 10 %, medium 33 %, high 57 % of pulls; 39 % of
    failures sits): the tipping impulses separate the levels' distributions of the leaky
    integrals, ``xcom_margin`` and ``sit_back_height`` split backward losses into sits and steps.
    On the nominal motions of 2026-12-14 (after the MT change, e224aae) the same seed gives low
    2 %, medium 22 %, high 69 %, 42 % sits; lowering the thresholds raises medium and high but
    not low (tip 0.018: 2/35/76 %). The reaction time (0.2 s median) only delays the response to
    a detected loss, so it leaves these rates unchanged; with it the failure onsets (pull -> STEP / SIT) fall near Holmes's
    (trials.csv, InputBounds rows: STEP 0.54-0.67 s, SIT 0.47-0.52 s median per strategy).
    """

    tip_impulse: float = 0.024  # leaky tipping impulse per kg (over the toes) that forces a step [N m s/kg]
    heel_impulse: float = 0.040  # the same backwards, over the heels [N m s/kg]
    slip_impulse: float = 0.05  # leaky sliding impulse per kg (= velocity) that forces a step [m/s]
    leak: float = 0.3  # time constant of the leaky integrals (recovery by ankle/hip strategy) [s]
    sit_back_height: float = 0.38  # balance lost backwards with the hip this close to its seated height -> sit [m]
    step_delay: float = 0.15  # step start -> toe marker 0.0762 m away [s]
    reaction_time: float = 0.2  # loss of balance -> the subject steps or gives up the rise (median) [s]
    reverse_time: float = 0.2  # giving up: the rise slows to a halt and reverses over this time [s]
    sit_velocity: float = 0.02  # both CoM velocity components below -this [m/s]
    sit_hold: float = 0.02  # ... for this long (a sustained move back towards the seat) [s]
    xcom_margin: float = 0.012  # extrapolated CoM this far beyond the toes / behind the heels -> balance lost [m]
    sit_seat_load: float = 0.05  # seat reloaded with this fraction of body weight after seat-off = back on the seat
    tip_tolerance: float = 0.005  # CoP this far beyond the support still counts as rocking [m]
    after_failure: float = 1.0  # recording continues this long after a failure [s]
    after_standing: float = 1.0  # recording continues this long after standing [s]


@dataclass
class TrialSpec:
    """One trial to simulate.

    ``paths`` is the optimised nominal motion (of the trial's strategy and foot position),
    ``scale`` stretches it in time (trial-to-trial tempo), ``pre`` is the quiet sitting before the
    motion starts [s], ``pull`` the cable pull (onset on the trial clock) or None,
    ``reaction_time`` the subject's reaction to a loss of balance in this trial [s] (None: the
    rules' median).
    """

    trial_id: str
    paths: mot.MotionPaths
    nominal_events: mot.MotionEvents
    scale: float = 1.0
    pre: float = 0.8
    pull: CablePull | None = None
    labels: dict = field(default_factory=dict)
    reaction_time: float | None = None

    def __post_init__(self) -> None:
        if self.reaction_time is not None and not (0.0 <= self.reaction_time < 2.0):
            raise TrialSimulationError(f"trial {self.trial_id}: reaction_time must be in [0, 2) s, got {self.reaction_time}")

    @property
    def shift(self) -> float:
        first = min(float(t[0]) for t in self.paths.times)
        return self.pre - mot.T_SIT_END - self.scale * (first - mot.T_SIT_END)

    def to_trial_clock(self, t_nominal: float) -> float:
        """Time on the trial clock of a time on the nominal motion's clock."""
        return mot.T_SIT_END + self.shift + self.scale * (t_nominal - mot.T_SIT_END)

    @property
    def true_onset(self) -> float:
        return self.to_trial_clock(self.nominal_events.onset)

    @property
    def true_duration(self) -> float:
        return self.scale * self.nominal_events.duration

    @property
    def planned_end(self) -> float:
        return self.to_trial_clock(self.nominal_events.standing) + OutcomeRules().after_standing


@dataclass
class TrialResult:
    """A simulated trial sampled at 480 Hz on the trial clock (t = 0 at the recording start)."""

    spec: TrialSpec
    t: Array
    theta: Array
    dtheta: Array
    ddtheta: Array
    tau: Array
    seat: Array  # seat force on the body [N] (x, y)
    cable: Array  # net horizontal cable force [N]
    com: Array
    com_vel: Array
    com_acc: Array
    cop: Array
    foot_violation: BoolArray  # per frame
    outcome: str  # "success", "step" or "sit"
    events: dict[str, float]  # onset, seat_off, perturbation_onset, step|sit, standing, end
    step_direction: float = 0.0  # +1 forward, -1 backward, 0 none
    sit_reason: str = ""  # why the subject gave up the rise (sits only)
    #: while monitored: max tip/heel/slip impulse over its threshold, max extrapolated-CoM
    #: excursion beyond the toes and behind the heels [m] (-inf: never monitored)
    balance_peaks: tuple[float, ...] = ()


def reference(body: tlm.ThreeLinkBody, spec: TrialSpec, t: Array) -> tuple[Array, Array, Array, Array]:
    """The trial's reference at times ``t`` on the trial clock: joint angles, velocities,
    accelerations (each (K, 3)) and the feed-forward joint moments of inverse dynamics (eqs. of
    Norman-Gerum & McPhee's model, seat contact included) of the time-scaled optimised motion."""
    x, dx, ddx = spec.paths.controls(t, spec.scale, spec.shift)
    th, dth, ddth, _ = tlm.controls_to_joint_space(body, x, dx, ddx)
    ff = tlm.inverse_dynamics(body, th, dth, ddth, spec.paths.seat_height).tau
    return th, dth, ddth, ff


class TrialStepper:
    """Forward simulation of a batch of trials of one body, advanced one integration step at a time.

    :func:`simulate_trials` runs it over precomputed cable forces; the live simulated subject
    (``sts_monitor.ros.simulated_subject_node``) feeds it the rig's force sample by sample. Each
    integration step (``dt`` = 1/960 s, semi-implicit Euler):

    1. controller: feed-forward moments of the reference + joint PD on the relative angles + an
       ankle balance term on the CoM (an ankle strategy: ``m g (com_kp Δx + com_kd Δv_x)`` on the
       ankle moment, Δ = actual minus reference CoM), saturated at the strength limits. The
       joint PD alone is weaker than gravity's toppling stiffness ``m g h`` about the ankle, so a
       standing subject slowly fell backwards; with the CoM term, quiet standing settles;
    2. forward dynamics with seat contact and the net cable force at the waist;
    3. every ``SUBSTEPS`` steps (one 480 Hz frame): the record and the in-loop balance check of
       :class:`OutcomeRules` (leaky tipping/slipping impulses → step; sit-back rule → the
       reference runs back to the seat).

    Parameters
    ----------
    body : ThreeLinkBody
    specs : list of TrialSpec
    gains, rules : ControllerGains, OutcomeRules
    t_end : float, optional
        Length of the simulated window [s]; default the latest planned end of the batch.
    """

    def __init__(self, body: tlm.ThreeLinkBody, specs: list[TrialSpec], gains: ControllerGains = ControllerGains(),
                 rules: OutcomeRules = OutcomeRules(), t_end: float | None = None) -> None:
        if not specs:
            raise TrialSimulationError("TrialStepper needs at least one TrialSpec")
        self.body, self.specs, self.gains, self.rules = body, list(specs), gains, rules
        b = self.b = len(specs)
        self.dt = 1.0 / (FRAME_RATE * SUBSTEPS)
        t_end = max(s.planned_end for s in specs) if t_end is None else float(t_end)
        self.n = n = int(np.ceil(t_end * FRAME_RATE * SUBSTEPS)) + 1
        self.t: Array = np.arange(n, dtype=np.float64) * self.dt
        refs = [reference(body, s, self.t) for s in specs]
        th_r = np.stack([r[0] for r in refs])  # (B, n, 3)
        dth_r = np.stack([r[1] for r in refs])
        self.ff = np.stack([r[3] for r in refs])
        self.phi_r = tlm.relative_angles(th_r)
        self.dphi_r = tlm.relative_angles(dth_r)
        com_r, vcom_r, _ = tlm.com_state(body, th_r, dth_r, np.zeros_like(th_r))
        self.xc_r, self.vc_r = com_r[..., 0], vcom_r[..., 0]
        self._aw = (body.masses / body.masses.sum()) @ tlm._coeffs(body)  # CoM = sum_j aw_j e(theta_j)
        self.seat_h = np.array([s.paths.seat_height for s in specs])
        self.kp = body.mass * np.asarray(gains.kp)
        self.kd = body.mass * np.asarray(gains.kd)
        self.mg = body.mass * tlm.G
        self.nd = int(round(gains.com_delay / self.dt))
        self._err = np.zeros((max(self.nd, 1), b))  # ring of past balance errors
        self.th = th_r[:, 0].copy()
        self.dth = np.zeros((b, 3))
        self.nf = (n - 1) // SUBSTEPS + 1
        self.rec = {k: np.zeros((b, self.nf, 3)) for k in ("theta", "dtheta", "ddtheta", "tau")}
        self.rec_seat = np.zeros((b, self.nf, 2))
        self.rec_cable = np.zeros((b, self.nf))
        self.k = 0  # next integration step
        self._rows = np.arange(b)
        self._zeros = np.zeros(b)
        self.onset = np.array([s.true_onset for s in specs])
        self.window_end = np.array([s.to_trial_clock(s.nominal_events.standing) + 0.8 for s in specs])
        self.y_sit = np.array([s.paths.postures.y_sit for s in specs])
        self.decay = np.exp(-1.0 / (FRAME_RATE * rules.leak))
        self.jf, self.jb, self.js = np.zeros(b), np.zeros(b), np.zeros(b)
        # highest impulse / threshold reached (tip, heel, slip) and extrapolated-CoM excursions
        # beyond the toes / behind the heels [m] while monitored
        self.peaks = np.full((b, 5), -np.inf)
        self.seat_off = np.zeros(b, dtype=bool)
        self.lost = np.full(b, -1)  # frame index of the loss of balance (step)
        self.lost_dir = np.zeros(b)
        self.sit_back = np.full(b, -1)  # integration step at which the reference starts back to the seat
        self.gave_up = np.full(b, -1)  # frame at which the loss of balance (sit-back) was sensed
        self.n_reverse = max(0.0, rules.reverse_time / self.dt)
        self.react = np.array([rules.reaction_time if s.reaction_time is None else s.reaction_time for s in specs])
        self.sit_reason = [""] * b
        self.thr_t, self.thr_h = rules.tip_impulse * body.mass, rules.heel_impulse * body.mass
        self.thr_s = rules.slip_impulse * body.mass

    @property
    def done(self) -> bool:
        """The whole window has been stepped."""
        return self.k >= self.n

    @property
    def frames_recorded(self) -> int:
        return (self.k - 1) // SUBSTEPS + 1 if self.k > 0 else 0

    def step(self, cable: Array | float) -> None:
        """One integration step with the net horizontal cable force ``cable`` [N] (per trial)."""
        if self.done:
            raise TrialSimulationError(f"the trial window of {self.n} steps has been stepped through")
        k, body, rows = self.k, self.body, self._rows
        fcx = np.broadcast_to(np.asarray(cable, dtype=float), (self.b,))
        back = (self.sit_back >= 0) & (k >= self.sit_back)
        # reference index: forward, or, for trials sitting back, a reference clock whose rate goes
        # linearly from +1 to -1 over ``reverse_time`` (the rise slows to a halt and reverses)
        # and then runs back to the seat at the rise's speed
        u = (k - self.sit_back).astype(float)
        nr = self.n_reverse
        phase = np.where(u < nr, u - u * u / nr, nr - u) if nr > 0 else -u
        kr = np.where(back, np.clip(np.rint(self.sit_back + phase), 0, self.n - 1).astype(int), k)
        sgn = np.where(back, np.where(u < nr, 1.0 - 2.0 * u / max(nr, 1.0), -1.0), 1.0)
        th, dth = self.th, self.dth
        phi = tlm.relative_angles(th)
        dphi = tlm.relative_angles(dth)
        tau = self.ff[rows, kr] + self.kp * (self.phi_r[rows, kr] - phi) + self.kd * (sgn[:, None] * self.dphi_r[rows, kr] - dphi)
        e0, e1 = np.cos(th), np.sin(th)
        xc = e0 @ self._aw
        vc = (-e1 * dth) @ self._aw
        err = self.gains.com_kp * (xc - self.xc_r[rows, kr]) + self.gains.com_kd * (vc - sgn * self.vc_r[rows, kr])
        if self.nd > 0:
            slot = k % self.nd
            late = self._err[slot].copy() if k >= self.nd else err
            self._err[slot] = err
            err = late
        tau[:, 0] += self.mg * err
        lo, hi = body.strength_bounds(th, dth)
        tau = np.clip(tau, lo, hi)
        fc = np.stack([fcx, self._zeros], axis=-1)
        ddth, fseat = tlm.forward_accelerations(body, th, dth, tau, self.seat_h, fc)
        if k % SUBSTEPS == 0:
            self._frame(k // SUBSTEPS, th, dth, ddth, tau, fseat, fc, xc, vc)
        self.dth = dth + self.dt * ddth
        self.th = th + self.dt * self.dth
        self.k = k + 1

    def _frame(self, j: int, th: Array, dth: Array, ddth: Array, tau: Array, fseat: Array, fc: Array,
               xc: Array, vc: Array) -> None:
        body, r = self.body, self.rules
        self.rec["theta"][:, j] = th
        self.rec["dtheta"][:, j] = dth
        self.rec["ddtheta"][:, j] = ddth
        self.rec["tau"][:, j] = tau
        self.rec_seat[:, j] = fseat
        self.rec_cable[:, j] = fc[:, 0]
        tk = self.t[self.k]
        self.seat_off |= (fseat[:, 1] <= 1e-6) & (tk >= self.onset)
        active = self.seat_off & (tk <= self.window_end) & (self.lost < 0) & (self.gave_up < 0)
        if not active.any():
            return
        ld = tlm.foot_loads(body, th, dth, ddth, tau, fseat, fc)
        front = ld.normal * np.maximum(ld.cop - body.mtp, 0.0)
        back = ld.normal * np.maximum(body.heel - ld.cop, 0.0)
        self.jf = np.where(active, self.jf * self.decay + front / FRAME_RATE, self.jf)
        self.jb = np.where(active, self.jb * self.decay + back / FRAME_RATE, self.jb)
        self.js = np.where(active, self.js * self.decay + np.maximum(ld.error_slip, 0.0) / FRAME_RATE, self.js)
        # extrapolated CoM (x + v/omega0, omega0 = sqrt(g/h); Hof et al. 2005): outside the
        # support, no ankle moment the foot can transmit brings the CoM back over the feet
        y_floor = (np.sin(th) @ self._aw) + body.ankle_height
        xcom = xc + vc / np.sqrt(tlm.G / np.maximum(y_floor, 0.1))
        ahead, behind = xcom - body.mtp, body.heel - xcom
        cur = np.stack([self.jf / self.thr_t, self.jb / self.thr_h, self.js / self.thr_s, ahead, behind], -1)
        self.peaks = np.where(active[:, None], np.maximum(self.peaks, cur), self.peaks)
        out_fwd = ahead > r.xcom_margin
        out_back = (behind > r.xcom_margin) & (vc < 0.0)
        tipping = (self.jf > self.thr_t) | (self.jb > self.thr_h) | (self.js > self.thr_s)
        lost = active & (tipping | out_fwd | out_back)
        lost_dir = np.where(out_fwd, 1.0, np.where(out_back, -1.0,
                            np.where(self.jf / self.thr_t >= self.jb / self.thr_h, 1.0, -1.0)))
        # sit-back rule: losing balance backwards while the hip is still low, the subject cannot
        # step back (the seat is there): it gives up the rise and sits back down
        hip_y = tlm.joint_positions(body, th)["hip"][:, 1]
        low = (hip_y - self.y_sit) < r.sit_back_height
        give_up = lost & (lost_dir < 0) & low
        for i in np.nonzero(give_up)[0]:
            # the reference keeps rising for the reaction time, then mirrors back to the seat
            self.gave_up[i] = j
            self.sit_back[i] = self.k + int(round(self.react[i] / self.dt))
            self.sit_reason[i] = ("extrapolated CoM behind the heels" if out_back[i]
                                  else "backward loss of foot equilibrium")
        step = lost & ~give_up
        self.lost = np.where(step, j, self.lost)
        self.lost_dir = np.where(step, lost_dir, self.lost_dir)

    def results(self) -> list[TrialResult]:
        """Outcome rules applied to each trial's record (up to the last recorded frame)."""
        nf = self.frames_recorded
        tf = self.t[::SUBSTEPS][:nf]
        return [
            _finish(self.body, self.specs[i], tf, {k: v[i, :nf] for k, v in self.rec.items()}, self.rec_seat[i, :nf],
                    self.rec_cable[i, :nf], self.rules, int(self.lost[i]), float(self.lost_dir[i]),
                    int(self.gave_up[i]), self.sit_reason[i], tuple(float(x) for x in self.peaks[i]),
                    float(self.react[i]))
            for i in range(self.b)
        ]


def simulate_trials(
    body: tlm.ThreeLinkBody,
    specs: list[TrialSpec],
    gains: ControllerGains = ControllerGains(),
    rules: OutcomeRules = OutcomeRules(),
) -> list[TrialResult]:
    """Simulate trials of one body as one batch (:class:`TrialStepper`, 4 substeps per frame).

    Parameters
    ----------
    body : ThreeLinkBody
    specs : list of TrialSpec
        The trials; they may use different motions, seats, tempos and pulls.
    gains, rules : ControllerGains, OutcomeRules

    Returns
    -------
    list of TrialResult
        In the order of ``specs``; each trimmed to its own recording window.
    """
    if not specs:
        return []
    st = TrialStepper(body, specs, gains, rules)
    cable = np.zeros((st.b, st.n))
    for i, s in enumerate(specs):
        if s.pull is not None:
            cable[i] = s.pull.net_force(st.t)
    for k in range(st.n):
        st.step(cable[:, k])
    return st.results()


def _first(mask: BoolArray) -> int:
    idx = np.nonzero(mask)[0]
    return int(idx[0]) if idx.size else -1


def _first_sustained(mask: BoolArray, n: int) -> int:
    """First index from which ``mask`` holds for ``n`` consecutive samples (-1 if never)."""
    if n <= 1:
        return _first(mask)
    run = np.convolve(mask.astype(float), np.ones(n), mode="valid")
    return _first(run >= n - 0.5)


def _finish(
    body: tlm.ThreeLinkBody,
    spec: TrialSpec,
    t: Array,
    rec: dict[str, Array],
    seat: Array,
    cable: Array,
    rules: OutcomeRules,
    i_lost: int = -1,
    lost_dir: float = 0.0,
    i_gave_up: int = -1,
    gave_up_reason: str = "",
    balance_peaks: tuple[float, ...] = (),
    reaction_time: float | None = None,
) -> TrialResult:
    """Outcome and events of a recorded trial (Holmes §2.1.3 ground-truth rules).

    ``i_lost`` is the frame of an in-loop loss of foot equilibrium that makes the subject step,
    ``i_gave_up`` the frame at which the loss that makes the subject sit back was sensed (-1:
    neither). The step starts ``reaction_time`` after ``i_lost`` (event ``step_start``) and is
    stamped ``step_delay`` later.
    A sit is a trial in which, after seat-off, the subject came back onto the seat (or gave up the
    rise); its SIT event is the first instant after seat-off from which both CoM velocity
    components stay below ``-sit_velocity`` for ``sit_hold`` s (v_x < 0 and v_y < 0).
    """
    th, dth, ddth, tau = rec["theta"], rec["dtheta"], rec["ddtheta"], rec["tau"]
    fc = np.stack([cable, np.zeros_like(cable)], axis=-1)
    loads = tlm.foot_loads(body, th, dth, ddth, tau, seat, fc)
    com, vel, acc = tlm.com_state(body, th, dth, ddth)
    tip = (loads.cop > body.mtp + rules.tip_tolerance) | (loads.cop < body.heel - rules.tip_tolerance)
    slip = loads.error_slip > 1.0
    lift = loads.normal < 0.0
    viol = tip | slip | lift
    onset = spec.true_onset
    idx = np.arange(len(t))
    i_on = int(np.searchsorted(t, onset))
    i_off = _first((seat[:, 1] <= 1e-6) & (idx >= i_on))
    y_floor = com[:, 1] + body.ankle_height
    events: dict[str, float] = {"onset": float(onset)}
    if spec.pull is not None:
        events["perturbation_onset"] = float(spec.pull.onset)
    # sit: back on the seat after seat-off (or the rise given up in the loop)
    i_sit = -1
    if i_off >= 0:
        weight = body.mass * tlm.G
        i_back = _first((seat[:, 1] > rules.sit_seat_load * weight) & (idx > i_off))
        if i_back >= 0 or i_gave_up >= 0:
            stop = i_back if i_back >= 0 else len(t)
            mask = (vel[:, 0] < -rules.sit_velocity) & (vel[:, 1] < -rules.sit_velocity) & (idx > i_off) & (idx < stop)
            i_sit = _first_sustained(mask, max(1, int(round(rules.sit_hold * FRAME_RATE))))
            if i_sit < 0 and i_back >= 0:
                i_sit = i_back  # dropped back onto the seat without a backward CoM velocity
    react = rules.reaction_time if reaction_time is None else reaction_time
    t_step = t[i_lost] + react + rules.step_delay if i_lost >= 0 else np.inf
    t_sit = t[i_sit] if i_sit >= 0 else np.inf
    outcome = "success"
    step_dir = 0.0
    t_fail = np.inf
    if np.isfinite(t_step) or np.isfinite(t_sit):
        if t_step <= t_sit:
            outcome, t_fail = "step", float(t_step)
            events["balance_lost"] = float(t[i_lost])
            events["step_start"] = float(t[i_lost] + react)
            step_dir = lost_dir
        else:
            outcome, t_fail = "sit", float(t_sit)
            if i_gave_up >= 0:
                events["balance_lost"] = float(t[i_gave_up])
        events[outcome] = t_fail
    if i_off >= 0 and (outcome == "success" or t[i_off] < t_fail):
        events["seat_off"] = float(t[i_off])
    if outcome == "success":
        i_st = _first(y_floor >= 0.99 * y_floor.max())
        events["standing"] = float(t[i_st])
        end = min(float(t[i_st]) + rules.after_standing, float(t[-1]))
    else:
        end = min(t_fail + rules.after_failure, float(t[-1]))
    keep = t <= end + 1e-9
    events["end"] = float(t[keep][-1])
    sl = slice(0, int(keep.sum()))
    return TrialResult(
        spec, t[sl], th[sl], dth[sl], ddth[sl], tau[sl], seat[sl], cable[sl], com[sl], vel[sl], acc[sl],
        loads.cop[sl], viol[sl], outcome, events, step_dir, gave_up_reason if outcome == "sit" else "", balance_peaks,
    )

"""simulated_subject: the synthesiser's three-link subject stood up in real time, reacting to the cable.

On each cue (TrialEvent TRIAL_START on ``/sts/perturbation/cue``; its JSON detail names the
strategy) the subject rises after a short, random pause: the forward dynamics and the
torque-limited tracking controller of :mod:`sts_monitor.core.synth.perturbed_trial` (same gains,
integration step of 1/960 s and strength limits) are stepped frame by frame against the wall
clock, with the net cable force from ``/sts/cable_force`` as the external force at the waist: each
integration step uses the rig's sample stamped at or before its instant, so the pull the manager
commands, shaped by the rig, is what the body feels, whatever the scheduling jitter. The trial is
recorded at the synthesiser's 480 Hz.

Published (REP-103, x anterior, z up; stamps = the simulated instant):

* ``/sts/markers`` (MarkerSet; sensor QoS) — the markers of :mod:`sts_monitor.core.synth.markers`
  with white noise; a step moves the foot markers as the synthesiser does;
* ``/sts/seat_force`` (WrenchStamped; force.z = vertical seat reaction on the body);
* ``/sts/com`` (ComState SIMULATED) only when ``publish_com`` is true (then do not run com_estimator);
* ``/sts/sim/trial_events`` (TrialEvent) — ground truth from the synthesiser's outcome rules,
  computed on the recorded trial when it ends, and one JSON line per trial in ``ground_truth_log``.

A step must show in the markers when it happens: the synthesiser's in-loop balance check runs at
its 480 Hz as the trial is stepped (:class:`TrialStepper`), and the foot markers move as theirs
do; the ground truth written at the end of the trial is their outcome rules
(``perturbed_trial.TrialStepper.results``) applied to the recorded trial. After
the trial window the subject sits down again (a smooth kinematic return to the seated posture) and
rests until the next cue.
"""

from __future__ import annotations

import bisect
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from geometry_msgs.msg import Point, WrenchStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from sts_monitor.core.synth import markers as ms
from sts_monitor.core.synth import perturbed_trial as pt
from sts_monitor.core.synth import session_plan as sp
from sts_monitor.core.synth import session_simulation as ss
from sts_monitor.core.synth import motion as mot
from sts_monitor.core.synth import three_link_model as tlm
from sts_monitor.errors import StsMonitorError
from sts_monitor_msgs.msg import ComState, MarkerSet, TrialEvent
from sts_monitor.ros_support.node_common import run_node
from sts_monitor.core.vocabulary import STRATEGIES, Topic, relative

CUE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
KINDS = {"onset": TrialEvent.KIND_ONSET, "seat_off": TrialEvent.KIND_SEAT_OFF,
         "perturbation_onset": TrialEvent.KIND_PERTURBATION_ONSET, "step": TrialEvent.KIND_STEP,
         "sit": TrialEvent.KIND_SIT, "standing": TrialEvent.KIND_STANDING, "end": TrialEvent.KIND_TRIAL_END}
SIT_DOWN_S = 1.5


def _stamp(t_wall: float):
    from builtin_interfaces.msg import Time

    sec = int(math.floor(t_wall))
    return Time(sec=sec, nanosec=int((t_wall - sec) * 1e9))


@dataclass
class LiveTrial:
    """One trial being stepped: the synthesiser's stepper (a batch of one) and the cue it answers."""

    cue_id: str
    strategy: str
    spec: pt.TrialSpec
    t0_wall: float
    sim: pt.TrialStepper

    @property
    def lost_at(self) -> float | None:
        """Time of the loss of balance that makes the subject step, on the trial clock [s]; None if none."""
        j = int(self.sim.lost[0])
        return None if j < 0 else j / pt.FRAME_RATE

    @property
    def lost_dir(self) -> float:
        """Direction of that loss of balance: +1 forward, -1 backward, 0 if none."""
        return float(self.sim.lost_dir[0])

    @property
    def sat_back(self) -> bool:
        """The subject gave up the rise (it sits back down once its reaction time has passed)."""
        return bool(self.sim.gave_up[0] >= 0)

    def record(self, key: str) -> np.ndarray:
        """The 480 Hz record so far: ``t``, ``cable`` or ``seat``."""
        n = self.sim.frames_recorded
        if key == "t":
            return self.sim.t[::pt.SUBSTEPS][:n]
        return {"cable": self.sim.rec_cable, "seat": self.sim.rec_seat}[key][0, :n]


class TrialStepper:
    """The synthesiser's simulation (:class:`perturbed_trial.TrialStepper`) advanced one frame at a time.

    A frame is ``sub`` integration steps of the synthesiser's stepper, each with the cable force
    ``force_at(wall time)`` from the rig; everything else (controller, strength limits, in-loop
    balance check, sit-back rule, outcome rules) is the synthesiser's own code, so a live trial and
    the batch simulation of the same pull agree to rounding.

    Parameters
    ----------
    body : ThreeLinkBody
    frame_rate : float
        Frames per second; must divide the synthesiser's 480 Hz (120, 240, 480).
    """

    def __init__(self, body: tlm.ThreeLinkBody, frame_rate: float, gains: pt.ControllerGains = pt.ControllerGains(),
                 rules: pt.OutcomeRules = pt.OutcomeRules()) -> None:
        sub = pt.FRAME_RATE * pt.SUBSTEPS / frame_rate
        if abs(sub - round(sub)) > 1e-9 or round(sub) % pt.SUBSTEPS:
            raise StsMonitorError(f"frame_rate {frame_rate} Hz must divide {pt.FRAME_RATE:.0f} Hz (e.g. 120, 240, 480)")
        self.body, self.gains, self.rules, self.sub = body, gains, rules, int(round(sub))

    def start(self, cue_id: str, strategy: str, spec: pt.TrialSpec, t0_wall: float) -> LiveTrial:
        """A trial ready to step: the reference over the whole window, the initial state."""
        t_end = spec.planned_end + self.rules.after_failure + 0.5
        return LiveTrial(cue_id, strategy, spec, t0_wall, pt.TrialStepper(self.body, [spec], self.gains, self.rules, t_end))

    def done(self, tr: LiveTrial) -> bool:
        """The trial window has been stepped through."""
        return tr.sim.k + self.sub > tr.sim.n

    def finish(self, tr: LiveTrial) -> pt.TrialResult:
        """The synthesiser's outcome rules on the recorded trial (with the in-loop loss of balance)."""
        return tr.sim.results()[0]

    def step_frame(self, tr: LiveTrial, force_at: Callable[[float], float]
                   ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """Advance one frame (``sub`` substeps); returns (t, theta, CoM [x, y, vx, vy, ax, ay], seat force)."""
        sim = tr.sim
        j = sim.k // pt.SUBSTEPS  # the frame recorded by this call's first substep
        for _ in range(self.sub):
            sim.step(force_at(tr.t0_wall + sim.t[sim.k]))
        th, dth, ddth = (sim.rec[k][0, j] for k in ("theta", "dtheta", "ddtheta"))
        com, vel, acc = tlm.com_state(self.body, th, dth, ddth)
        return float(sim.t[j * pt.SUBSTEPS]), th.copy(), np.concatenate([com, vel, acc]), sim.rec_seat[0, j].copy()


class SimulatedSubject(Node):
    """Real-time stepping of the synthesiser's subject (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__("simulated_subject")
        d = self.declare_parameter
        d("session_seed", 0)
        d("subject_index", 0)
        d("frame_rate", 240.0)
        d("max_degree", 5)
        d("cache_dir", str(Path.home() / ".cache" / "sts_monitor" / "nominal"))
        d("seed", 1)
        d("marker_noise", 0.0015)
        d("publish_com", False)
        d("frame_id", "world")
        d("ground_truth_log", "")
        d("pause_min_s", 0.4)
        d("pause_max_s", 1.0)
        g = lambda n: self.get_parameter(n).value  # noqa: E731
        cfg = sp.SessionConfig(seed=int(g("session_seed")))
        subjects = sp.draw_subjects(cfg, lambda sex, h, m: mot.thighs_horizontal_seat_height(tlm.make_body(sex, h, m)))
        self.subject = subjects[int(g("subject_index"))]
        s = self.subject
        self.body = tlm.make_body(s.sex, s.height, s.mass, s.strength)
        from sts_monitor.core.synth.nominal_provider import make_cached_provider

        provider = make_cached_provider(Path(g("cache_dir")), int(g("max_degree")))
        self.motions: dict[str, mot.MotionPaths] = {}
        self.events: dict[str, mot.MotionEvents] = {}
        for st in STRATEGIES:
            t = time.monotonic()
            self.motions[st] = provider(self.body, s, st)
            self.events[st] = ss.nominal_events(self.body, self.motions[st])
            self.get_logger().info(f"{s.subject} {st}: nominal motion ready ({time.monotonic() - t:.1f} s), "
                                   f"T = {self.events[st].duration:.2f} s")
        self.rate = float(g("frame_rate"))
        self.rng = np.random.default_rng(int(g("seed")))
        self.noise = float(g("marker_noise"))
        self.frame_id = str(g("frame_id"))
        self.publish_com = bool(g("publish_com"))
        self.pause = (float(g("pause_min_s")), float(g("pause_max_s")))
        self.gt_path = Path(g("ground_truth_log")) if g("ground_truth_log") else None
        self.rules = pt.OutcomeRules()
        self.stepper = TrialStepper(self.body, self.rate, rules=self.rules)
        self.sub = self.stepper.sub
        self.cable_buf: list[tuple[float, float]] = []
        self.cable_stamps: list[float] = []
        self.trial: LiveTrial | None = None
        self.pending_cue: tuple[str, str, float] | None = None
        self.sitting_down: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None  # t0, th_from, th_to, foot
        self.seated_theta = self._reference(self._spec("N", "idle"), np.array([0.0]))[0][0]
        self.pose = self.seated_theta.copy()
        self.foot = np.zeros(2)
        self.t_next = time.time()
        self.n_trials = 0
        self.last_com: np.ndarray | None = None
        self.pub_markers = self.create_publisher(MarkerSet, relative(Topic.MARKERS), qos_profile_sensor_data)
        self.pub_seat = self.create_publisher(WrenchStamped, relative(Topic.SEAT_FORCE), qos_profile_sensor_data)
        self.pub_com = self.create_publisher(ComState, relative(Topic.COM), qos_profile_sensor_data) if self.publish_com else None
        self.pub_truth = self.create_publisher(TrialEvent, relative(Topic.SIM_TRIAL_EVENTS), RELIABLE)
        self.create_subscription(WrenchStamped, relative(Topic.CABLE_FORCE), self.on_cable, RELIABLE)
        self.create_subscription(TrialEvent, relative(Topic.PERTURBATION_CUE), self.on_cue, CUE_QOS)
        self.create_timer(1.0 / self.rate, self.on_timer)
        self.get_logger().info(f"subject {s.subject} ({s.sex}, {s.height:.2f} m, {s.mass:.1f} kg) seated; "
                               f"{self.rate:.0f} Hz frames, {self.sub} substeps")

    # ---- trial construction ------------------------------------------------------------------
    def _spec(self, strategy: str, cue_id: str, scale: float = 1.0, pre: float = 0.5) -> pt.TrialSpec:
        return pt.TrialSpec(cue_id, self.motions[strategy], self.events[strategy], scale=scale, pre=pre)

    def _reference(self, spec: pt.TrialSpec, t: np.ndarray):
        return pt.reference(self.body, spec, t)

    def on_cue(self, msg: TrialEvent) -> None:
        if msg.kind != TrialEvent.KIND_TRIAL_START:
            return
        try:
            strategy = json.loads(msg.detail).get("strategy", "N")
        except (json.JSONDecodeError, AttributeError):
            strategy = "N"
        if strategy not in self.motions:
            self.get_logger().error(f"cue {msg.trial_id}: unknown strategy {strategy!r}")
            return
        self.pending_cue = (msg.trial_id, strategy, time.time() + float(self.rng.uniform(*self.pause)))

    def on_cable(self, msg: WrenchStamped) -> None:
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if self.cable_stamps and stamp <= self.cable_stamps[-1]:
            return  # out of order: keep the buffer sorted
        self.cable_buf.append((stamp, float(msg.wrench.force.x)))
        self.cable_stamps.append(stamp)
        if len(self.cable_buf) > 4000:
            del self.cable_buf[:2000], self.cable_stamps[:2000]

    def _start(self, cue_id: str, strategy: str, t0_wall: float) -> None:
        # the synthesiser's trial-to-trial tempo about the subject's own optimised motion
        # (session_plan.TEMPO_SIGMA / TEMPO_RANGE): much faster rises exceed the subject's strength
        sigma = sp.TEMPO_SIGMA[strategy]
        tempo = float(np.clip(np.exp(self.rng.normal(-0.5 * sigma * sigma, sigma)), *sp.TEMPO_RANGE))
        spec = self._spec(strategy, cue_id, scale=tempo, pre=0.3)
        self.trial = self.stepper.start(cue_id, strategy, spec, t0_wall)
        self.n_trials += 1
        self.get_logger().info(f"trial {self.n_trials} ({cue_id}): {strategy}, T = {spec.true_duration:.2f} s")

    # ---- stepping -----------------------------------------------------------------------------
    def _force_at(self, t_wall: float) -> float:
        """Net cable force [N] acting at wall time ``t_wall``: the rig's sample stamped at or before it.

        Looking the force up by stamp (not "the latest message") keeps the pulse the body feels
        independent of when this process happens to be scheduled.
        """
        buf = self.cable_buf
        if not buf:
            return 0.0
        i = bisect.bisect_right(self.cable_stamps, t_wall) - 1
        return float(buf[i][1]) if i >= 0 else 0.0

    def _step_frame(self, tr: LiveTrial) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        return self.stepper.step_frame(tr, self._force_at)

    def _foot_offset(self, tr: LiveTrial, t: float) -> np.ndarray:
        if tr.lost_at is None or tr.sat_back:
            return np.zeros(2)
        probe = pt.TrialResult(tr.spec, np.array([t]), np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)),
                               np.zeros((1, 3)), np.zeros((1, 2)), np.zeros(1), np.zeros((1, 2)), np.zeros((1, 2)),
                               np.zeros((1, 2)), np.zeros(1), np.zeros(1, dtype=bool), "step",
                               {"balance_lost": tr.lost_at, "step_start": tr.lost_at + float(tr.sim.react[0])},
                               tr.lost_dir)
        zero = ms.true_markers(self.body, pt.TrialResult(**{**probe.__dict__, "outcome": "success"}), 0.0,
                               self.rules.step_delay)
        moved = ms.true_markers(self.body, probe, 0.0, self.rules.step_delay)
        return moved[0, 0] - zero[0, 0]

    def _finish(self, tr: LiveTrial) -> None:
        rec = {k: tr.record(k) for k in ("t", "cable")}
        res = self.stepper.finish(tr)
        on = np.nonzero(np.abs(rec["cable"]) > 0.5)[0]
        pull_t = float(rec["t"][on[0]]) if on.size else math.nan
        truth = {"cue_id": tr.cue_id, "strategy": tr.strategy, "outcome": res.outcome,
                 "events": res.events, "t0_wall": tr.t0_wall, "true_onset": tr.spec.true_onset,
                 "true_duration": tr.spec.true_duration, "pull_onset": pull_t,
                 "pull_percent_sts": (pull_t - tr.spec.true_onset) / tr.spec.true_duration if on.size else None,
                 "peak_net_force": float(np.max(np.abs(rec["cable"]))) if rec["cable"].size else 0.0,
                 "balance_lost_at": tr.lost_at, "sat_back": tr.sat_back}
        if on.size:
            res.events["perturbation_onset"] = pull_t
        for name, t_ev in res.events.items():
            if name in KINDS:
                e = TrialEvent(trial_id=tr.cue_id, kind=KINDS[name],
                               percent_sts=(t_ev - tr.spec.true_onset) / tr.spec.true_duration, detail="ground truth")
                e.header.stamp = _stamp(tr.t0_wall + t_ev)
                e.header.frame_id = self.frame_id
                self.pub_truth.publish(e)
        if self.gt_path is not None:
            with open(self.gt_path, "a", encoding="utf-8") as fh:
                fh.write(json.dumps(truth) + "\n")
        self.get_logger().info(f"trial {tr.cue_id}: ground truth {res.outcome}"
                               + (f", pull at {truth['pull_percent_sts']:.3f} %STS" if on.size else ""))

    # ---- publishing ---------------------------------------------------------------------------
    def _publish(self, t_wall: float, theta: np.ndarray, foot: np.ndarray, seat: np.ndarray,
                 com: np.ndarray | None) -> None:
        pts = tlm.joint_positions(self.body, theta[None])
        ah = self.body.ankle_height
        lab = np.array([0.0, ah])
        xy = np.array([[self.body.mtp, ms.FOOT_MARKER_HEIGHT], [self.body.heel, ms.FOOT_MARKER_HEIGHT], [0.0, ah],
                       pts["knee"][0] + lab, pts["hip"][0] + lab, pts["c7"][0] + lab, pts["head"][0] + lab])
        xy[:3] += foot
        if self.noise > 0:
            xy = xy + self.rng.normal(0.0, self.noise, size=xy.shape)
        stamp = _stamp(t_wall)
        m = MarkerSet(subject=self.subject.subject, names=list(ms.MARKER_NAMES),
                      positions=[Point(x=float(x), y=0.0, z=float(y)) for x, y in xy], visible=[True] * len(xy))
        m.header.stamp, m.header.frame_id = stamp, self.frame_id
        self.pub_markers.publish(m)
        w = WrenchStamped()
        w.header.stamp, w.header.frame_id = stamp, self.frame_id
        w.wrench.force.x, w.wrench.force.z = float(seat[0]), float(seat[1])
        self.pub_seat.publish(w)
        if self.pub_com is not None and com is not None:
            c = ComState(valid=True, source=ComState.SOURCE_SIMULATED, subject=self.subject.subject)
            c.header.stamp, c.header.frame_id = stamp, self.frame_id
            c.position.x, c.position.z = float(com[0]), float(com[1])
            c.velocity.x, c.velocity.z = float(com[2]), float(com[3])
            c.acceleration.x, c.acceleration.z = float(com[4]), float(com[5])
            self.pub_com.publish(c)

    def _seated_frame(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        seat_h = self.motions["N"].seat_height
        fseat = tlm.seat_force(self.body, theta[None], np.zeros((1, 3)), seat_h)[0][0]
        com = tlm.com_state(self.body, theta[None], np.zeros((1, 3)), np.zeros((1, 3)))[0][0]
        weight = np.array([0.0, self.body.mass * tlm.G])
        return (fseat if fseat[1] > 0 else weight * 0.75), np.concatenate([com, np.zeros(4)])

    def on_timer(self) -> None:
        t_cb = time.monotonic()
        try:
            self._frames()
        finally:
            took = time.monotonic() - t_cb
            if took > 0.05:
                self.get_logger().warning(f"frame callback took {took * 1e3:.0f} ms")

    def _frames(self) -> None:
        now = time.time()
        period = 1.0 / self.rate
        # Never skip frames (a jump in the stamps would look like a data gap to the monitor); when
        # the machine is overloaded, catch up in bursts of at most 0.25 s of frames per callback.
        budget = max(1, int(0.25 * self.rate))
        lag = now - self.t_next
        if lag > 1.0 and int(lag) != getattr(self, "_lag_reported", 0):
            self._lag_reported = int(lag)
            self.get_logger().warning(f"simulation is {lag:.1f} s behind the wall clock (machine overloaded)")
        while self.t_next <= now and budget > 0:
            budget -= 1
            t_wall = self.t_next
            self.t_next += period
            tr = self.trial
            if tr is None and self.pending_cue is not None and t_wall >= self.pending_cue[2]:
                cue, strategy, _ = self.pending_cue
                self.pending_cue = None
                self._start(cue, strategy, t_wall)
                tr = self.trial
            if tr is not None:
                t, theta, com, seat = self._step_frame(tr)
                foot = self._foot_offset(tr, t)
                self._publish(tr.t0_wall + t, theta, foot, seat, com)
                self.last_com = com
                if self.stepper.done(tr):
                    self._finish(tr)
                    self.trial = None
                    self.sitting_down = (t_wall, theta.copy(), self.seated_theta.copy(), foot.copy())
                continue
            theta, foot = self.seated_theta, np.zeros(2)
            if self.sitting_down is not None:
                t0, a, b, f0 = self.sitting_down
                s = float(ms._smoothstep(np.array((t_wall - t0) / SIT_DOWN_S)))
                theta, foot = a + (b - a) * s, f0 * (1.0 - s)
                if s >= 1.0:
                    self.sitting_down = None
            seat, com = self._seated_frame(theta)
            if self.last_com is not None:  # kinematic return: velocity by backward difference
                com[2:4] = (com[:2] - self.last_com[:2]) * self.rate
            self.last_com = com
            self._publish(t_wall, theta, foot, seat, com)


def main(args: list[str] | None = None) -> int:
    """Run the node (``python -m sts_monitor.ros.simulated_subject_node --ros-args ...``)."""
    return run_node(SimulatedSubject, args)


if __name__ == "__main__":
    sys.exit(main())

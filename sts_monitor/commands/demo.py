"""``sts-monitor demo``: the live pipeline on the demo session, over DDS, in real time.

Starts ``com_estimator`` and ``balance_monitor`` (plain processes with ``--ros-args``, the same
parameter files a lab uses), a recorder for their outputs and our small bag player, which plays the
demo session from ``bags/`` into DDS at its recorded pace (``ros2 bag`` does not exist in a pip
install). When the session has been played it stops everything cleanly, prints the alert timeline
and the accuracy against the session's ground truth, and replays the same bag without DDS to show
that the two give identical outputs (:func:`sts_monitor.apps.demo.run_demo`).

Every process gets this run's own ``ROS_DOMAIN_ID`` (``--domain``; default from the pid) and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, so nothing leaves the machine.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path
from typing import Any

from sts_monitor.errors import CommandError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``demo`` subcommand."""
    p = subparsers.add_parser("demo", help="live demo: nodes + real-time playback of the demo session + accuracy",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--bag", default=None, help="session bag to play (default bags/demo_session)")
    p.add_argument("--profile", default=None, help="subject profile (default: the one in config/demo_profile/)")
    p.add_argument("--out", default=None, help="folder for the recorded outputs (default: a new temp folder)")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed (1 = real time)")
    p.add_argument("--strategy", default="N")
    p.add_argument("--controller", default=None,
                   help="basin controller (default: config/balance_monitor.yaml's, inputbounds)")
    p.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID for this run")
    p.add_argument("--until", type=float, default=None, help="play only the first this many seconds of the bag")
    p.add_argument("--sensor-qos", action="store_true",
                   help="run the nodes with their configured sensor-data (best-effort) QoS instead of lossless")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the demo; print the timeline, the parity and the online scores (exit 1 unless live == replay)."""
    from sts_monitor.apps.demo import default_bag, default_profile, run_demo
    from sts_monitor.apps.node_processes import ros_env
    from sts_monitor.core.evaluation.session_scores import headline
    from sts_monitor.core.evaluation.summary_text import caught_failures, describe
    from sts_monitor.io.replay import timeline

    bag = Path(args.bag) if args.bag else default_bag()
    profile = Path(args.profile) if args.profile else default_profile()
    if not bag.exists():
        raise CommandError(f"the demo bag {bag} does not exist; make it with the command in bags/README.md")
    if not profile.exists():
        raise CommandError(f"the profile {profile} does not exist; make it from a calibration session of the same "
                           "simulated subject: `sts-monitor simulate --out /tmp/calib --seed 4 --subjects 1` then "
                           "`sts-monitor fit /tmp/calib --out config/demo_profile`")
    out_dir = Path(args.out or tempfile.mkdtemp(prefix="sts_demo_"))
    out_dir.mkdir(parents=True, exist_ok=True)
    if (out_dir / "live_outputs").exists():
        raise CommandError(f"{out_dir / 'live_outputs'} already exists; choose another --out")
    print(f"demo: playing {bag} in real time (x{args.rate:g}) through com_estimator -> balance_monitor ...", flush=True)
    demo = run_demo(bag, profile, out_dir, ros_env(args.domain), rate=args.rate, reliable=not args.sensor_qos,
                    strategy=args.strategy, controller=args.controller, until_s=args.until)
    info = demo.live
    print(f"demo: live run took {demo.live_s:.1f} s; nodes exited with "
          f"{info['com_estimator_rc']} / {info['balance_monitor_rc']}; recorded {info.get('recorded')}")
    print("\nalert timeline:")
    for line in timeline(demo.replay):
        print("  " + line)
    par = demo.parity
    same = "identical" if par.get("identical") else "DIFFERENT"
    print(f"\nlive over DDS vs replay: {same} — " + ", ".join(
        f"{t}: {v['live']} live / {v['replay']} replay" for t, v in par.items() if isinstance(v, dict)))
    print("\nhow the monitor did against the session's ground truth (online, causal; the shipped demo profile was "
          "calibrated on another session of the same simulated subject (config/demo_profile/README.md) and nothing "
          "was tuned on this bag, but 12 trials are no test: docs/exoskeleton_contract.md §9 gives the held-out "
          "figures):")
    for line in describe(demo.scores):
        print("  " + line)
    print("\nin short: " + caught_failures(demo.scores))
    print(f"\ndemo: outputs and accuracy.json in {out_dir}")
    summary: dict[str, Any] = {"parity": par, **{k: headline(g) for k, g in demo.scores.items()}}
    print(json.dumps(summary, default=str))
    return 0 if demo.parity.get("identical") else 1

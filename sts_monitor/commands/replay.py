"""``sts-monitor replay BAG --profile P --out OUT.mcap``: the live pipeline on a bag, without DDS.

Runs exactly what the live nodes run (``com_estimator`` → ``balance_monitor``, through
:mod:`sts_monitor.messages.pipeline` and the same parameter files), as fast as it can, and writes
BalanceState / RiskAlert / TrialEvent to an MCAP bag. Never imports rclpy: messages are read and
written with rosbags. With the same bag, profile and parameters, the outputs equal those of a live
run over DDS (``processing_latency`` aside, which is a wall-clock measurement). The engine is
:func:`sts_monitor.io.replay.run_replay`, the accuracy :func:`sts_monitor.io.session_evaluation.evaluate_session`.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from sts_monitor.errors import CommandError, StsMonitorError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``replay`` subcommand."""
    p = subparsers.add_parser("replay", help="run the live monitor on a bag, without DDS, as fast as possible",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("bag", help="session bag (folder with metadata.yaml)")
    p.add_argument("--profile", required=True, help="subject profile (.npz)")
    p.add_argument("--out", required=True,
                   help="new bag folder for BalanceState / RiskAlert / TrialEvent (OUT or OUT.mcap: the folder OUT)")
    p.add_argument("--strategy", default=None, help="N | MT | QS (default: the parameter file's)")
    p.add_argument("--params", default=None, help="balance_monitor parameter YAML (default config/balance_monitor.yaml)")
    p.add_argument("--com-params", default=None, help="com_estimator parameter YAML (default config/com_estimator.yaml)")
    p.add_argument("--com-source", choices=("auto", "markers", "com"), default="auto",
                   help="CoM to judge: estimated from /sts/markers, the bag's /sts/com (an external CoM source, "
                        "e.g. OpenSim RT), or auto: the markers when they hold every marker the CoM model needs, "
                        "else /sts/com")
    p.add_argument("--com-direct", action="store_true", help="the same as --com-source com")
    p.add_argument("--until", type=float, default=None, help="replay only the first this many seconds of the bag")
    p.add_argument("--follow-strategy", action="store_true",
                   help="switch the strategy at each TRIAL_START to the trial's labelled one (as the demo does live)")
    p.add_argument("--summary", default=None, help="also write a JSON summary here")
    p.add_argument("--quiet", action="store_true", help="do not print the alert timeline")
    p.add_argument("--evaluate", action="store_true",
                   help="also score the outputs against the session's ground truth and the offline Appendix B "
                        "normalisation (per strategy; needs TRIAL_START labels)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Replay the bag, print the timeline, the accuracy (``--evaluate``) and a JSON summary."""
    # imported here: the CLI imports every command module to build its parser
    from sts_monitor.io.node_params import load_params
    from sts_monitor.io.profile import load_profile
    from sts_monitor.io.replay import run_replay, timeline
    from sts_monitor.io.session_evaluation import evaluate_by_strategy

    try:
        prof = load_profile(args.profile)
        params, com_params = load_params(args.params, args.com_params)
        res = run_replay(args.bag, prof, args.strategy, params, com_params, out=args.out,
                         follow_strategy=args.follow_strategy, until_s=args.until,
                         com_source="com" if args.com_direct else args.com_source)
    except StsMonitorError as exc:
        raise CommandError(str(exc)) from exc
    if not args.quiet:
        for line in timeline(res):
            print(line)
    rate = len(res.states) / res.elapsed_s if res.elapsed_s > 0 else float("nan")
    summary: dict[str, Any] = {
        "bag": str(args.bag), "profile": str(args.profile), "out": str(res.out), "subject": prof.subject,
        "com_source": res.com_source, "messages_in": res.messages_in, "balance_states": len(res.states),
        "invalid_samples": res.invalid_samples, "alerts": len(res.alerts),
        "events": len(res.events), "elapsed_s": round(res.elapsed_s, 3), "samples_per_s": round(rate, 1),
        "counters": res.counters}
    print(f"replay: {len(res.states)} states ({res.invalid_samples} without a valid CoM), {len(res.alerts)} alerts, "
          f"{len(res.events)} events in {res.elapsed_s:.2f} s ({rate:.0f} samples/s), CoM from {res.com_source} "
          f"-> {res.out}")
    if res.all_invalid:
        return _all_invalid(args, res, summary)
    full = summary
    if args.evaluate:
        from sts_monitor.core.evaluation.session_scores import headline
        from sts_monitor.core.evaluation.summary_text import describe
        from sts_monitor.io.detection_scores import score_outputs

        online = score_outputs(args.bag, res.states, res.latencies, res.events, float(com_params["lag_s"]))
        print("against the session's ground truth (online, causal):")
        for line in describe(online, per_trial=not args.quiet):
            print("  " + line)
        # and the offline Appendix B comparison, in the summary
        accuracy = evaluate_by_strategy(args.bag, prof, res, params["controller"], float(com_params["lag_s"]))
        summary["accuracy"] = {st: {k: v for k, v in acc.items() if k != "trials"} for st, acc in accuracy.items()}
        summary["online"] = {k: headline(g) for k, g in online.items()}
        full = dict(summary, accuracy_trials={st: acc["trials"] for st, acc in accuracy.items()})
    if args.summary:  # the file also has the per-trial rows of the evaluation
        Path(args.summary).write_text(json.dumps(full, indent=2, default=str))
    print(json.dumps(summary, default=str))
    return 0


def _all_invalid(args: argparse.Namespace, res: Any, summary: dict[str, Any]) -> int:
    """Say loudly that nothing could be judged, write the summary without accuracy, exit 3."""
    source = "the bag's /sts/com" if res.com_source == "com" else "/sts/markers (com_estimator)"
    print(f"replay: ERROR: none of the {len(res.states)} samples had a valid CoM (CoM from {source}): every "
          "judgement is UNKNOWN, so there is nothing to score and no accuracy is reported. Check the CoM source "
          "(--com-source), the marker names the CoM model needs, the frame_id and the frame rate.", file=sys.stderr)
    summary.update(all_invalid=True, accuracy=None)
    if args.summary:
        Path(args.summary).write_text(json.dumps(summary, indent=2, default=str))
    print(json.dumps(summary, default=str))
    return 3

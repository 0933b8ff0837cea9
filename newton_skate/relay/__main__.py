"""``python -m newton_skate.relay handover|show|evaluate|plot|pack-cache|unpack-cache`` (the training relay's commands).

    python -m newton_skate.relay handover --run logs/pump/<run> --out policies/pump [--gpu-minutes X]
    python -m newton_skate.relay show policies/pump [--json]
    python -m newton_skate.relay evaluate policies/pump --time-scale 0.05 --trials 2
    python -m newton_skate.relay plot policies/pump [--out docs/figures/relay_pump.png]   # learning curves
    python -m newton_skate.relay pack-cache .warp_cache $OUT
    python -m newton_skate.relay unpack-cache .warp_cache_parts .warp_cache
    python -m newton_skate.relay apply <files_at>   # here: unpack a GPU chunk's relay_<gait>.tar + cache parts
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from newton_skate.tasks import GAITS


def main(argv: list[str] | None = None) -> int:
    """Parse the command line and run one relay command; errors print one line and return 2."""
    parser = argparse.ArgumentParser(prog="python -m newton_skate.relay", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    h = sub.add_parser("handover", help="hand a training chunk over to policies/<gait>")
    h.add_argument("--run", type=Path, required=True, help="the chunk's train.py folder, logs/<gait>/<run>")
    h.add_argument("--out", type=Path, required=True, help="the relay folder, policies/<gait>")
    h.add_argument("--gait", choices=tuple(GAITS), help="checked against the run's gait")
    h.add_argument("--gpu-minutes", type=float, help="this chunk's GPU wall clock [min] (default: measured)")
    h.add_argument("--checkpoint", type=Path, help="default: the run's last model_<it>.pt")
    h.add_argument("--device", help="evaluation device (default: the run's)")
    h.add_argument("--trials", type=int, default=16, help="trials per command (default 16)")
    h.add_argument("--time-scale", type=float, default=1.0, help="shorten the evaluation (< 1; CPU tests)")
    h.add_argument("--with-optimizer", action="store_true", help="also write optimizer.pt (~12 MB more)")
    h.add_argument("--no-eval", action="store_true", help="skip the evaluation (state, ONNX and row only)")
    h.add_argument("--force", action="store_true", help="replace a relay of another lineage in --out")
    s = sub.add_parser("show", help="print a relay folder's state and one row per hand-over")
    s.add_argument("path", type=Path)
    s.add_argument("--json", action="store_true", help="one JSON document: the state and every progress.csv column")
    e = sub.add_parser("evaluate", help="run the hand-over evaluation on a relay folder or checkpoint")
    e.add_argument("path", type=Path, nargs="?", help="relay folder, state.pt or model_<it>.pt; omit: untrained")
    e.add_argument("--gait", choices=tuple(GAITS))
    e.add_argument("--device", default=None)
    e.add_argument("--trials", type=int, default=16)
    e.add_argument("--time-scale", type=float, default=1.0)
    e.add_argument("--stochastic", action="store_true",
                   help="sample the policy's actions (its training noise) instead of its mean: motion only noise makes")
    f = sub.add_parser("plot", help="draw a relay's learning curves (progress.csv + the chunks' iteration logs)")
    f.add_argument("path", type=Path, help="the relay folder, policies/<gait>")
    f.add_argument("--out", type=Path, help="the figure (default: docs/figures/relay_<gait>.png of the checkout)")
    f.add_argument("--logs", type=Path, action="append", default=[],
                   help="also look for <LOGS>/<run>/iterations.jsonl here (repeatable; logs/relay/ and "
                        "benchmarks/results/*/ are searched anyway)")
    p = sub.add_parser("pack-cache", help="pack a Warp kernel cache into <= 16 MiB tar parts")
    p.add_argument("cache_dir", type=Path)
    p.add_argument("out_dir", type=Path)
    p.add_argument("--max-parts", type=int, default=4)
    u = sub.add_parser("unpack-cache", help="extract packed Warp kernel cache parts")
    u.add_argument("parts_dir", type=Path)
    u.add_argument("cache_dir", type=Path)
    c = sub.add_parser("check", help="exit 0 if a relay state can be resumed by this code, 3 if its layout differs")
    c.add_argument("path", type=Path)
    c.add_argument("--gait", choices=tuple(GAITS), required=True)
    a = sub.add_parser("apply", help="unpack what benchmarks/gpu_relay.sh returned into this checkout")
    a.add_argument("files_at", type=Path, help="the folder the GPU command's $OUT files came back to")
    a.add_argument("--repo", type=Path, default=Path("."), help="checkout root (default: .)")
    args = parser.parse_args(argv)
    try:
        return _run(args)
    except (FileNotFoundError, ValueError) as error:  # RelayStateError and CheckpointMismatchError included
        print(f"error: {error}", file=sys.stderr)
        return 2


def _run(args) -> int:
    if args.command == "handover":
        from newton_skate.relay.handover import handover

        config = args.run / "config.json"
        if args.gait is not None and config.is_file():
            gait = json.loads(config.read_text())["contract"]["gait"]
            if gait != args.gait:
                raise ValueError(f"--gait {args.gait} but {args.run} trained {gait}")
        handover(run_dir=args.run, out_dir=args.out, gpu_minutes=args.gpu_minutes, checkpoint=args.checkpoint,
                 device=args.device, trials=args.trials, time_scale=args.time_scale,
                 with_optimizer=args.with_optimizer, force=args.force, evaluate=not args.no_eval)
    elif args.command == "show":
        from newton_skate.relay.show import format_json, format_table, relay_summary

        summary = relay_summary(args.path)
        print(format_json(summary) if args.json else format_table(args.path, summary))
    elif args.command == "evaluate":
        from newton_skate.relay.evaluation import handover_evaluation

        gait = args.gait
        if gait is None:
            if args.path is None:
                raise ValueError("pass --gait for the untrained policy")
            from newton_skate.checkpoints.relay_state import is_relay_state, read_state

            if not is_relay_state(args.path):
                raise ValueError("pass --gait with a checkpoint file")
            gait = read_state(args.path)["gait"]
        import warp as wp

        from newton_skate.eval.evaluation import trained_sim_options

        device = args.device or ("cuda:0" if wp.is_cuda_available() else "cpu")
        path = None if args.path is None else Path(args.path)
        result = handover_evaluation(gait, args.path, device=device, trials=args.trials, time_scale=args.time_scale,
                                     stochastic=args.stochastic, sim_options=trained_sim_options(path))
        result.pop("engine")
        print(json.dumps(result, indent=2))
    elif args.command == "plot":
        from newton_skate.relay.plot import plot_relay

        drawn = plot_relay(args.path, args.out, log_roots=args.logs)
        runs = ", ".join(sorted(drawn.iteration_logs)) or "none"
        print(f"wrote {drawn.path} ({len(drawn.series)} series; chunk iteration logs: {runs})")
    elif args.command == "pack-cache":
        from newton_skate.relay.warp_cache import pack

        parts = pack(args.cache_dir, args.out_dir, max_parts=args.max_parts)
        total = sum(p.stat().st_size for p in parts)
        print(f"packed {args.cache_dir} into {len(parts)} part(s), {total / 2**20:.1f} MiB: "
              + " ".join(p.name for p in parts))
    elif args.command == "check":
        return check_compatible(args.path, args.gait)
    elif args.command == "apply":
        apply_results(args.files_at, args.repo)
    elif args.command == "unpack-cache":
        from newton_skate.relay.warp_cache import unpack

        print(f"extracted {unpack(args.parts_dir, args.cache_dir)} files into {args.cache_dir}")
    return 0


def check_compatible(path: Path, gait: str) -> int:
    """0 if the relay state at ``path`` fits this code's ``gait`` config (gait, observation/action layout), else 3
    with a one-line reason (no env is built: the layout signature needs only the config)."""
    from newton_skate.checkpoints.files import expected_layout
    from newton_skate.checkpoints.relay_state import read_state

    state = read_state(path)
    if state["gait"] != gait:
        print(f"incompatible: {path} holds gait {state['gait']!r}, not {gait!r}")
        return 3
    current = expected_layout(gait)
    if state["layout_signature"] != current:
        print(f"incompatible: {path} has observation/action layout {state['layout_signature']}, this code's {gait} "
              f"config has {current} (history length, terms, joints or action scales changed)")
        return 3
    print(f"compatible: {path} ({gait}, iteration {state['iteration']}, hand-over {state['relay'].get('hand_overs')})")
    return 0


def apply_results(files_at: Path, repo: Path) -> None:
    """Extract ``relay_<gait>.tar`` (policies/<gait>/*, logs/relay/<run>/*) into ``repo`` and move the Warp cache
    parts into ``repo/.warp_cache_parts/`` (replacing older parts), printing what changed."""
    import tarfile

    from newton_skate.relay.warp_cache import install_parts

    if not files_at.is_dir():
        raise FileNotFoundError(f"{files_at} does not exist")
    tars = sorted(files_at.rglob("relay_*.tar"))
    parts = sorted(files_at.rglob("warp_cache.tgz.part*"))
    if not tars and not parts:
        raise FileNotFoundError(f"{files_at} holds no relay_<gait>.tar and no warp_cache.tgz.partNN")
    for path in tars:
        with tarfile.open(path) as tar:
            names = tar.getnames()
            bad = [n for n in names if not (n.split("/")[0] == "policies" or n in ("logs", "logs/relay")
                                            or n.startswith("logs/relay/"))]
            if bad:
                raise ValueError(f"{path} holds unexpected paths {bad[:3]} (only policies/ and logs/relay/)")
            tar.extractall(repo, filter="data")
        gaits = sorted({n.split("/")[1] for n in names if n.startswith("policies/") and n.count("/") >= 1})
        print(f"extracted {path.name}: {len(names)} entries into {repo} (policies/{', policies/'.join(gaits)})")
    if parts:
        target = install_parts(parts, repo)
        print(f"copied {len(parts)} Warp cache part(s) to {target} (name it in the next run's carry)")


if __name__ == "__main__":
    sys.exit(main())

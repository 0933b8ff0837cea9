"""Every command answers a user's mistake with one ``error:`` line, a non-zero exit and no traceback, before it
builds an environment, and leaves no folder behind (newton_skate/cli.py and the entry points that use it).

All command lines run through their real ``__main__`` code in one fresh interpreter (tests/cli/driver.py), so
torch and Warp are imported once for the whole table.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
import torch

from newton_skate import MOTION_DIR
from newton_skate.robot import t1

REPO_ROOT = Path(__file__).resolve().parents[2]
DRIVER = Path(__file__).with_name("driver.py")
HAS_CUDA = torch.cuda.is_available()


def _checkpoint(path: Path, gait: str) -> Path:
    """A file in the layout rsl-rl's ``save`` writes (as much of it as the command-line check reads)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"actor_state_dict": {}, "iter": 0, "infos": {"newton_skate": {"gait": gait}}}, path)
    return path


def _relay_state(folder: Path, gait: str, layout: str = "0123456789abcdef") -> Path:
    """A relay folder whose ``state.pt`` has every key a relay state must have, of another observation/action
    layout than this code's (a relay trained before the layout changed, like the 2026-12-15 Push relay)."""
    from newton_skate.checkpoints.relay_state import FORMAT, REQUIRED_KEYS

    folder.mkdir(parents=True, exist_ok=True)
    state = dict.fromkeys(REQUIRED_KEYS, {}) | {"format": FORMAT, "gait": gait, "wheel_model": "slices:9",
                                                "layout_signature": layout, "iteration": 1, "sim_step_counter": 24,
                                                "learning_rate": 1e-4}
    torch.save(state, folder / "state.pt")
    return folder


def _clip(path: Path, *, rename: dict[str, str] | None = None, drop: tuple[str, ...] = ()) -> Path:
    """A 2 s GMR-format clip (.npz) cut from the committed Pump dataset, with joints renamed or dropped."""
    with np.load(MOTION_DIR / "pump_glide.npz") as data:
        frames = slice(0, 100)
        names = [n for n in t1.JOINT_NAMES if n not in drop]
        columns = [t1.JOINT_NAMES.index(n) for n in names]
        np.savez(path, fps=np.array(50.0), root_pos=data["root_pos"][frames], root_rot=data["root_quat_xyzw"][frames],
                 dof_pos=data["joint_pos"][frames][:, columns],
                 joint_names=np.array([(rename or {}).get(n, n) for n in names]))
    return path


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, Path]:
    """Broken and mismatched inputs of the kinds a new user passes."""
    root = tmp_path_factory.mktemp("inputs")
    corrupt = root / "corrupt.pt"
    corrupt.write_bytes(b"\x80\x02definitely not a checkpoint" * 10)
    whole = _checkpoint(root / "whole.pt", "pump")
    truncated = root / "truncated.pt"
    truncated.write_bytes(whole.read_bytes()[: whole.stat().st_size // 2])
    push_run = root / "logs" / "push" / "run"
    for iteration in (5, 10, 2):
        _checkpoint(push_run / f"model_{iteration}.pt", "push")
    empty = root / "empty_run"
    empty.mkdir()
    _checkpoint(root / "used_logs" / "pump" / "used" / "model_2.pt", "pump")  # an earlier run named "used"
    bad_usd = root / "bad.usda"
    bad_usd.write_text("#usda 1.0\n(\n  bad\n")  # the parser stops at line 3, column 3
    return {
        "root": root, "corrupt": corrupt, "truncated": truncated, "push_run": push_run, "empty": empty,
        "used_logs": root / "used_logs", "bad_usd": bad_usd,
        "missing": root / "no_such_model.pt",
        "stale_relay": _relay_state(root / "policies" / "pump", "pump"),
        "push_relay": _relay_state(root / "other" / "push", "push"),
        "wrong_joint": _clip(root / "wrong_joint.npz", rename={"Waist": "Waist_Yaw"}),
        "missing_joint": _clip(root / "missing_joint.npz", drop=("Waist",)),
        "built": root / "built" / "pump_glide.npz",
        "push_dataset": MOTION_DIR / "push_glide.npz",
        "out": root / "out",  # every command writes under here; it must stay absent
    }


def _cases(p: dict[str, Path]) -> dict[str, tuple[str, list[str], str]]:
    """name → (script or module, arguments, text the error line must contain)."""
    out = str(p["out"])
    train = ["--gait", "pump", "--log-root", out]
    evaluate = ["--gait", "pump", "--out-root", out]
    cases = {
        "train num-envs 0": ("train.py", [*train, "--num-envs", "0"], "--num-envs must be a positive integer"),
        "train unknown slice count": ("train.py", [*train, "--wheel-model", "slices:7"], "slices:7"),
        "train unknown wheel model": ("train.py", [*train, "--wheel-model", "wobble"], "unknown wheel model 'wobble'"),
        "train missing resume": ("train.py", [*train, "--resume", str(p["missing"])], "does not exist"),
        "train stale relay resume": ("train.py", [*train, "--resume", str(p["stale_relay"])],
                                     "trained with another observation/action layout (0123456789abcdef"),
        "train other-gait relay resume": ("train.py", [*train, "--resume", str(p["push_relay"])],
                                          "relay state of the push gait"),
        "train corrupt resume": ("train.py", [*train, "--resume", str(p["corrupt"])], "truncated or corrupt"),
        "train other-gait run folder": ("train.py", [*train, "--resume", str(p["push_run"])], "push gait"),
        "train other-gait motion file": ("train.py", [*train, "--motion-file", str(p["push_dataset"])],
                                         "dataset of the push gait"),
        "train negative budget": ("train.py", [*train, "--max-minutes", "-1"], "--max-minutes must be > 0"),
        "train reused run name": ("train.py", ["--gait", "pump", "--log-root", str(p["used_logs"]),
                                               "--run-name", "used"], "already holds a run (model_2.pt)"),
        "train unknown gait": ("train.py", ["--gait", "pmp", "--log-root", out], "--gait 'pmp': not one of pump, push"),
        "train mistyped flag": ("train.py", [*train, "--num-env", "3"],
                                "unrecognized option --num-env (did you mean --num-envs?);"),
        "train missing gait": ("train.py", ["--log-root", out], "missing --gait (required)"),
        "train two overrides after one --set": ("train.py", [*train, "--set", "env.task_reward_gain=3",
                                                             "ppo.learning_rate=1e-4"],
                                                "unrecognized argument ppo.learning_rate=1e-4 (each KEY=VALUE needs "
                                                "its own --set: --set ppo.learning_rate=1e-4)"),
        "train non-integer": ("train.py", [*train, "--num-envs", "four"], "--num-envs 'four': expected an integer"),
        "train non-number": ("train.py", [*train, "--disc-lr", "fast"], "--disc-lr 'fast': expected a number"),
        "evaluate truncated checkpoint": ("evaluate.py", [*evaluate, "--checkpoint", str(p["truncated"])],
                                          "truncated or corrupt"),
        "evaluate corrupt checkpoint": ("evaluate.py", [*evaluate, "--checkpoint", str(p["corrupt"])],
                                        "truncated or corrupt"),
        "evaluate folder without checkpoints": ("evaluate.py", [*evaluate, "--checkpoint", str(p["empty"])],
                                                "neither model_<it>.pt"),
        "evaluate other-gait run folder": ("evaluate.py", [*evaluate, "--checkpoint", str(p["push_run"])],
                                           "model_10.pt: checkpoint of the push gait"),
        "evaluate missing checkpoint": ("evaluate.py", [*evaluate, "--checkpoint", str(p["missing"])],
                                        "does not exist"),
        "evaluate stale relay folder": ("evaluate.py", [*evaluate, "--checkpoint", str(p["stale_relay"])],
                                        "trained with another observation/action layout"),
        "evaluate zero trials": ("evaluate.py", [*evaluate, "--trials", "0"], "--trials must be a positive integer"),
        "evaluate unknown protocol": ("evaluate.py", [*evaluate, "--protocols", "pump-swep"], "pump-swep"),
        "evaluate mistyped flag": ("evaluate.py", [*evaluate, "--trails", "2"], "(did you mean --trials?)"),
        "evaluate other-gait protocol": ("evaluate.py", [*evaluate, "--protocols", "pump-sweep", "push-velocity"],
                                         "push-velocity: not a protocol of the pump gait"),
        "evaluate unknown wheel model": ("evaluate.py", [*evaluate, "--wheel-model", "slices:4"], "slices:4"),
        "demo zero worlds": ("newton_skate.sim", ["demo", "--worlds", "0", "--rrd", f"{out}/d.rrd"],
                             "--worlds must be a positive integer"),
        "demo unknown slice count": ("newton_skate.sim", ["demo", "--wheel-model", "slices:2", "--rrd",
                                                          f"{out}/d.rrd"], "slices:2"),
        "demo rrd extension": ("newton_skate.sim", ["demo", "--rrd", f"{out}/demo.txt"], "ending in .rrd"),
        "contacts unknown wheel model": ("newton_skate.sim", ["contacts", "--wheel-models", "sphere", "disc"],
                                         "'disc'"),
        "motion build wrong joint name": ("newton_skate.motion", ["build", "--gait", "pump", "--source",
                                                                  str(p["wrong_joint"]), "--out", f"{out}/m.npz"],
                                          "unknown joint(s) ['Waist_Yaw']"),
        "motion build missing joint": ("newton_skate.motion", ["build", "--gait", "pump", "--source",
                                                               str(p["missing_joint"]), "--out", f"{out}/m.npz"],
                                        "pass --fill-missing NAME"),
        "motion build missing source": ("newton_skate.motion", ["build", "--gait", "pump", "--source",
                                                                f"{out}/clip.pkl"], "does not exist"),
        "analysis unknown wheel model": ("newton_skate.analysis", ["wheel", "--models", "sphere", "wobble"],
                                         "'wobble'"),
        "analysis plot extension": ("newton_skate.analysis", ["wheel", "--plot", f"{out}/wheel.jpg"],
                                    "ending in .png"),
        "usd missing asset": ("newton_skate.usd", ["inspect", "--path", f"{out}/t1.usda"], "file not found"),
        "usd unknown slice count": ("newton_skate.usd", ["inspect", "--variant", "slices:7"],
                                    "unknown variant 'slices:7' of wheelModel (have slices:1, slices:3, slices:9,"),
        "usd asset without --path": ("newton_skate.usd", ["inspect", f"{out}/t1.usda"],
                                     f"pass a file with --path: --path {out}/t1.usda"),
        "usd unreadable layer": ("newton_skate.usd", ["inspect", "--path", str(p["bad_usd"])],
                                 "bad.usda:3:3: Expected ) at 'bad'"),
        "demo non-integer worlds": ("newton_skate.sim", ["demo", "--worlds", "two"], "--worlds 'two': expected an"),
        "eval report missing metrics": ("newton_skate.eval", ["report", "--metrics", f"{out}/metrics.json"],
                                        "does not exist"),
    }
    for script, prefix in (("train.py", train), ("evaluate.py", evaluate),
                           ("newton_skate.sim", ["demo", "--rrd", f"{out}/d.rrd"])):
        if not HAS_CUDA:
            cases[f"{script} cuda without CUDA"] = (script, [*prefix, "--device", "cuda:0"], "no usable CUDA device")
    return cases


HELP_CASES: dict[str, tuple[str, list[str], str]] = {
    "train help": ("train.py", ["--help"], "usage: python train.py"),
    "evaluate help": ("evaluate.py", ["--help"], "usage: python evaluate.py"),
    **{f"{module} help": (module, ["--help"], f"usage: python -m {module}") for module in (
        "newton_skate.sim", "newton_skate.motion", "newton_skate.analysis", "newton_skate.usd", "newton_skate.eval")},
}
"""Help of every command: usage shows how it is run (not an absolute path to __main__.py)."""
BENCHMARKS = sorted(p.stem for p in (REPO_ROOT / "benchmarks").glob("*.py") if "tyro.cli(" in p.read_text())
BENCHMARK_HELP_CASES: dict[str, tuple[str, list[str], str]] = {
    f"benchmarks.{name} help": (f"benchmarks.{name}", ["--help"], f"usage: python -m benchmarks.{name} ")
    for name in BENCHMARKS}
"""Help of every benchmark: usage shows the ``python -m`` line, not the module's file path."""


def _fill_missing_case(p: dict[str, Path]) -> tuple[str, list[str], str]:
    """The clip that lacks a joint becomes a dataset once the error message's advice is followed."""
    return ("newton_skate.motion", ["build", "--gait", "pump", "--source", str(p["missing_joint"]), "--fill-missing",
                                    "Waist", "--out", str(p["built"])], "wrote ")


@pytest.fixture(scope="module")
def results(inputs, tmp_path_factory) -> dict[str, dict]:
    """Run every case once (one interpreter) and return the driver's results by case name."""
    cases = {**_cases(inputs), **HELP_CASES, **BENCHMARK_HELP_CASES,
             "motion build fill-missing": _fill_missing_case(inputs)}
    spec = tmp_path_factory.mktemp("cases") / "cases.json"
    spec.write_text(json.dumps([{"run": run, "args": args} for run, args, _ in cases.values()]))
    done = subprocess.run([sys.executable, str(DRIVER), str(spec)], capture_output=True, text=True, cwd=REPO_ROOT,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return dict(zip(cases, json.loads(done.stdout.strip().splitlines()[-1]), strict=True))


CASE_NAMES = sorted(_cases(defaultdict(Path)))


@pytest.mark.parametrize("name", CASE_NAMES)
def test_mistake_gets_one_error_line_before_anything_is_built(name, inputs, results):
    _, _, expected = _cases(inputs)[name]
    result = results[name]
    assert result["traceback"] is None, result["traceback"]
    assert result["code"] not in (0, None), result
    lines = [line for line in result["stderr"].splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), result["stderr"]
    assert "Traceback" not in result["stderr"] + result["stdout"]
    assert expected in lines[0], lines[0]
    assert result["heavy_imports"] == [], f"built something before failing: {result['heavy_imports']}"
    assert not inputs["out"].exists(), f"left {sorted(inputs['out'].rglob('*'))}"


@pytest.mark.parametrize("name", sorted(HELP_CASES))
def test_help_shows_how_to_run_the_command(name, results):
    _, _, expected = HELP_CASES[name]
    result = results[name]
    assert result["code"] == 0 and result["traceback"] is None, result
    assert expected in result["stdout"], result["stdout"][:300]
    assert "--verbose" in result["stdout"]  # the shared flag is announced in every help text
    assert "__main__.py" not in result["stdout"]


@pytest.mark.parametrize("name", sorted(BENCHMARK_HELP_CASES))
def test_benchmark_help_shows_how_to_run_it(name, results):
    _, _, expected = BENCHMARK_HELP_CASES[name]
    result = results[name]
    assert result["code"] == 0 and result["traceback"] is None, result
    assert result["stdout"].startswith(expected), result["stdout"][:200]
    assert str(REPO_ROOT) not in result["stdout"].splitlines()[0]


def test_help_texts_cover_the_options_that_had_none(results):
    help_text = " ".join(results["train help"]["stdout"].split())
    for phrase in ("Write model_<it>.pt every", "Where rsl-rl writes the training curves", "Root of the run folders"):
        assert phrase in help_text


def test_a_real_process_prints_one_line_and_verbose_shows_the_traceback():
    command = [sys.executable, "train.py", "--gait", "pump", "--num-envs", "0"]
    quiet = subprocess.run(command, capture_output=True, text=True, cwd=REPO_ROOT, timeout=120)
    assert quiet.returncode == 2
    assert quiet.stderr.strip() == "error: --num-envs must be a positive integer, got 0"
    verbose = subprocess.run([*command, "--verbose"], capture_output=True, text=True, cwd=REPO_ROOT, timeout=120)
    assert verbose.returncode != 0
    assert "Traceback (most recent call last)" in verbose.stderr and "CliError" in verbose.stderr


def test_motion_build_fills_missing_joints_when_asked(inputs, results):
    result = results["motion build fill-missing"]
    assert result["code"] == 0 and result["traceback"] is None, result["stderr"][-2000:]
    from newton_skate.motion.dataset import MotionDataset

    dataset = MotionDataset(inputs["built"])
    waist = t1.JOINT_NAMES.index("Waist")
    assert torch.allclose(dataset.states["joint_pos"][:, waist], torch.tensor(t1.default_joint_pos()["Waist"],
                                                                             dtype=dataset.states["joint_pos"].dtype))


def test_usd_parse_error_is_the_parser_message_without_the_cpp_trace(inputs, results):
    line = results["usd unreadable layer"]["stderr"].strip()
    assert "pxrInternal" not in line and ".cpp" not in line, line
    assert len(line.replace(str(inputs["bad_usd"]), "bad.usda")) < 150, line


def test_a_refused_run_name_leaves_the_earlier_run_as_it_was(inputs, results):
    assert results["train reused run name"]["code"] == 2
    assert sorted(p.name for p in (inputs["used_logs"] / "pump" / "used").iterdir()) == ["model_2.pt"]


def test_train_help_is_grouped_with_real_defaults_and_examples(results):
    text = results["train help"]["stdout"]
    for heading in ("run options", "relay options", "logging options", "performance options",
                    "discriminator options"):
        assert heading in text
    flat = " ".join(text.replace("│", " ").split())
    assert "(default: None)" not in flat and "{None}" not in flat
    assert "(default: a timestamp). (default" not in flat  # a default said once
    for flag, default in (("--disc-updates", "4"), ("--disc-batch-size", "1024"), ("--disc-lr", "2.5e-05")):
        assert f"{flag} " in flat and f"(default: {default})" in flat
    assert "--verbose " in flat and "--overwrite " in flat
    assert flat.count("python train.py --gait") >= 3  # the examples


def test_evaluate_help_lists_the_protocols(results):
    flat = " ".join(results["evaluate help"]["stdout"].replace("│", " ").split())
    for name in ("pump-sweep", "pump-long-horizon", "push-velocity", "push-support", "robustness"):
        assert name in flat
    assert "(default: None)" not in flat
    assert "examples:" in flat and flat.count("python evaluate.py --gait") >= 3  # as train.py's help


@pytest.mark.parametrize(("stale", "missing"), [("train stale relay resume", "train missing resume"),
                                                ("evaluate stale relay folder", "evaluate missing checkpoint")])
def test_a_stale_relay_folder_is_refused_as_fast_as_a_missing_path(stale, missing, results):
    """A relay folder of another observation/action layout is refused from its stored layout hash against the one
    the gait config gives, before an env is built (that took 50-117 s on a loaded CPU), so in about the time of a
    missing path. Both cases run in the same interpreter, after torch and Warp are imported."""
    assert results[stale]["code"] == 1 and results[missing]["code"] == 2
    assert results[stale]["heavy_imports"] == []
    assert results[stale]["seconds"] <= results[missing]["seconds"] + 2.0, (results[stale]["seconds"],
                                                                             results[missing]["seconds"])


def test_a_bad_wheel_model_for_usd_inspect_is_a_bad_argument(results):
    """docs/cli.md: exit 2 for a bad argument (an unknown wheel model), 1 for a bad file."""
    assert results["usd unknown slice count"]["code"] == 2
    assert results["usd asset without --path"]["code"] == 2
    assert results["usd missing asset"]["code"] == 1 and results["usd unreadable layer"]["code"] == 1

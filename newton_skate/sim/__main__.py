"""``python -m newton_skate.sim demo|contacts``: a recorded glide, or contact counts per wheel model."""

from __future__ import annotations

from pathlib import Path

import tyro

from newton_skate.cli import (
    VERBOSE_HELP,
    CliError,
    check_output_file,
    check_positive,
    resolve_device,
    run_main,
)
from newton_skate.robot.asset_check import check_wheel_model


def demo(
    worlds: int = 4,
    seconds: float = 5.0,
    rrd: Path = Path("demo.rrd"),
    wheel_model: str = "slices:9",
    push_speed: float = 1.0,
    device: str | None = None,
) -> None:
    """Push the robot forward on its skates, hold the skating crouch, record a rerun replay, check the physics.

    Args:
        worlds: Parallel worlds; world w is pushed to push_speed * (1 + 0.25 w).
        seconds: Glide duration [s].
        rrd: Rerun recording to write (open it with ``rerun <file>``).
        wheel_model: slices:1, slices:3, slices:9, slices:15, sphere, barrel or mesh.
        push_speed: Initial forward speed of world 0 [m/s].
        device: cpu or cuda:N (default: CUDA when available).
    """
    check_positive("--worlds", worlds)
    check_positive("--seconds", seconds, integer=False)
    check_positive("--push-speed", push_speed, integer=False)
    rrd = check_output_file(rrd, flag="--rrd", suffixes=(".rrd",))
    wheel_model = check_wheel_model(wheel_model)
    device = resolve_device(device)
    from newton_skate.sim.demo import run_glide

    report = run_glide(worlds=worlds, seconds=seconds, wheel_model=wheel_model, push_speed=push_speed,
                       device=device, rrd=rrd, progress=True)
    distance = report.root_pos[-1, :, 0] - report.root_pos[0, :, 0]
    print(
        f"wheel model {report.wheel_model}: {worlds} worlds × {seconds:g} s, {report.steps_per_second:,.0f} env-steps/s"
    )
    for w in range(worlds):
        v0, v1 = report.root_lin_vel[0, w, 0], report.root_lin_vel[-1, w, 0]
        print(f"  world {w}: glided {distance[w]:.2f} m, speed {v0:.3f} → {v1:.3f} m/s")
    print(
        f"  max rolling error |ωR - v|/v = {report.rolling_error(25):.5f}; max contacts/world "
        f"{int(report.contact_count.max())} (nconmax {report.extras['nconmax']})"
    )
    try:
        report.check()
    except AssertionError as failure:
        raise CliError(f"physics check failed: {failure} (recording kept at {rrd})", exit_code=1) from None
    print(f"physics checks passed; wrote {rrd}")


def contacts(
    wheel_models: tuple[str, ...] = ("sphere", "slices:1", "slices:3", "slices:9", "slices:15", "barrel", "mesh"),
    worlds: int = 2,
    seconds: float = 2.0,
    device: str | None = None,
) -> None:
    """Measure ground contacts per world and the env step rate for each wheel model during a glide."""
    check_positive("--worlds", worlds)
    check_positive("--seconds", seconds, integer=False)
    wheel_models = tuple(check_wheel_model(m, flag="--wheel-models") for m in wheel_models)
    device = resolve_device(device)
    from newton_skate.sim.demo import measure_contacts

    print("| wheel model | contacts/world max | mean | nconmax | env-steps/s | overflow |")
    print("|---|---|---|---|---|---|")
    for model in wheel_models:
        row = measure_contacts(model, worlds=worlds, seconds=seconds, device=device)
        print(
            f"| {row['wheel_model']} | {row['contacts_max']} | {row['contacts_mean']:.1f} | {row['nconmax']} | "
            f"{row['env_steps_per_s']:,.0f} | {row['overflow']} |"
        )


def main(argv: list[str] | None = None) -> None:
    """Dispatch the subcommands."""
    tyro.extras.subcommand_cli_from_dict({"demo": demo, "contacts": contacts}, args=argv,
                                         prog="python -m newton_skate.sim",
                                         description=f"Simulator demos. {VERBOSE_HELP}")


if __name__ == "__main__":
    run_main(main)

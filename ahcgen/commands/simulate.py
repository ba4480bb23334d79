"""`ahcgen simulate`: a generated controller in closed loop with the true constrained plant.

Exit codes: 0 the run completed; 1 the run stopped (left the constraint's region, singular
Mbar, NaN, divergence; the partial CSV is kept), or, with --strict, it completed but lost the
contact after the settling window or crossed a joint limit; 2 bad input (robot.yaml or
options)."""
import click

from ahcgen.controllers import CONTROLLERS


def _parse_gain(text: str):
    """NAME=VALUE with VALUE a number or a comma-separated diagonal."""
    from ahcgen.description.schema import FORCE_LAW_GAIN_NAMES, GAIN_NAMES
    from ahcgen.errors import InputError

    name, sep, value = text.partition("=")
    names = GAIN_NAMES + FORCE_LAW_GAIN_NAMES  # checks.check_gain: whose
    if not sep or name.strip() not in names:
        raise InputError("simulate", "--gain", f"expected NAME=VALUE with NAME one of {' '.join(names)}, got {text!r}")
    try:
        items = [float(x) for x in value.split(",")]
    except ValueError:
        raise InputError("simulate", "--gain", f"{name}: not a number or a comma-separated list: {value!r}") from None
    return name.strip(), items[0] if len(items) == 1 else items


@click.command("simulate")
@click.argument("robot", type=click.Path())  # the loader says "not a regular file" in its own format
@click.option("--controller", type=click.Choice([c.cli_name for c in CONTROLLERS]), required=True)
@click.option("--backend", type=click.Choice(["python", "c"]), default="python", show_default=True)
@click.option("--duration", type=float, default=None, help="Seconds to simulate [default: the trajectory's].")
@click.option("--initial-error", type=float, default=0.05, show_default=True,
              help="Initial position error added to every independent joint (rad or m).")
@click.option("--param-scale", type=float, default=0.8, show_default=True,
              help="Initial estimate: the parameters of F times the nominal inertias.")
@click.option("--kf", type=float, default=None, help="Force gain Kf (scalar) instead of robot.yaml's.")
@click.option("--gain", "gains", multiple=True, metavar="NAME=VALUE",
              help="Override a gain of robot.yaml (repeatable), e.g. --gain Kv=20,20,1 --gain Gamma=1.")
@click.option("--force-feedback", type=click.Choice(["algebraic", "delayed"]), default="algebraic", show_default=True,
              help="algebraic: the paper's continuous force loop; delayed: the force sampled one tick earlier.")
@click.option("--force-law", type=click.Choice(["paper", "integral"]), default=None,
              help="paper: the paper's K of (3.5); integral: with integral action on the force error "
                   "(docs/theory.md section 9). Default: robot.yaml's force_law (paper).")
@click.option("--plant", type=click.Choice(["rigid", "mujoco"]), default="rigid", show_default=True,
              help="rigid: the paper's constrained plant; mujoco: MuJoCo with a soft contact (robot.yaml contact:).")
@click.option("--force-noise", type=float, default=0.0, show_default=True, metavar="SIGMA",
              help="mujoco: Gaussian noise (std, N) on the measured contact force.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the force noise.")
@click.option("--substeps", type=int, default=10, show_default=True,
              help="mujoco: physics steps per control tick (torque held).")
@click.option("--set", "plant_numbers", multiple=True, metavar="NAME=VALUE",
              help="A number of the true plant from robot.yaml, changed without rebuilding the controller "
                   "(repeatable): contact.stiffness, contact.damping_ratio, contact.friction, "
                   "joint.<NAME>.viscous|coulomb|armature, payload.mass (docs/sweep.md).")
@click.option("--plot", type=click.Path(dir_okay=False), default=None, help="Write a figure (PNG).")
@click.option("--csv", "csv_path", type=click.Path(dir_okay=False), default=None, help="Write the time series.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@click.option("--strict", is_flag=True,
              help="Exit 1 (the reason on one line) when the contact is lost after the settling window, "
                   "a joint limit is crossed, or the run stops.")
@click.option("--settle", type=float, default=0.2, show_default=True, metavar="S",
              help="--strict: seconds after t = 0 in which a lost contact is not a failure.")
def simulate_cmd(robot, controller, backend, duration, initial_error, param_scale, kf, gains, force_feedback,
                 force_law, plant, force_noise, seed, substeps, plant_numbers, plot, csv_path, as_json, strict, settle):
    """Closed loop on the true constrained plant; prints tracking and force errors."""
    import json
    import sys

    from ahcgen.errors import InputError
    from ahcgen.simulate.recorder import CsvWriteError
    from ahcgen.simulate.run import Options, SimulationFailure, format_summary, prepare, simulate

    opts = Options(controller=controller, backend=backend, duration=duration, initial_error=initial_error,
                   param_scale=param_scale, kf=kf, force_feedback=force_feedback,
                   gains=dict(_parse_gain(g) for g in gains), plant=plant, force_noise=force_noise, seed=seed,
                   substeps=substeps, force_law=force_law, settle=settle)
    opts.validate(robot)
    _check_before_run(robot, opts, csv_path, plot)
    numbers = parse_plant_numbers(robot, plant_numbers, plant)
    spec, pkg, _ = prepare(robot, backend=backend, progress=lambda m: click.echo(f"ahcgen: {m}", err=True),
                           force_law=force_law)
    if numbers:  # the plant changes; the controller stays the one built from robot.yaml
        from ahcgen.simulate import overrides

        spec = overrides.apply(spec, numbers)
    try:
        result = simulate(spec, pkg, opts, csv_path=csv_path)
    except CsvWriteError as exc:  # a full disk, /dev/full, /proc/...: the option's target, one line
        raise InputError(robot, "--csv", exc.problem) from None
    except SimulationFailure as exc:
        _report_failure(robot, exc, csv_path, plot, as_json)
        sys.exit(1)
    if plot:
        _plot(robot, result, plot)
    click.echo(json.dumps(result.summary, indent=2) if as_json else format_summary(result.summary))
    verdict = result.summary["strict"]
    if strict and not verdict["passed"]:
        click.echo(f"ahcgen: {robot}: --strict: {verdict['reason']}", err=True)
        sys.exit(1)


def _check_before_run(robot: str, opts, csv_path, plot) -> None:
    """Everything that can be checked before the run starts (nothing is written yet): the
    bounds of the numbers, the gains, the output files, the compiler, the run's length, a
    plane or sphere surface with mujoco installed for the MuJoCo plant (before any build)."""
    from ahcgen.commands.checks import (check_c_compiler, check_gain, check_output_file,
                                        check_simulation_bounds, figure_formats)
    from ahcgen.description.load import load_robot

    check_simulation_bounds(robot, opts.initial_error, opts.param_scale, opts.kf)
    if opts.gains:
        law = opts.force_law or load_robot(robot).force_law.law
        for name, value in opts.gains.items():
            check_gain(robot, opts.controller, name, value, law)
    if csv_path:
        check_output_file(robot, "--csv", csv_path)
    if plot:
        check_output_file(robot, "--plot", plot, figure_formats())
    if opts.backend == "c":
        check_c_compiler(robot)
    check_run_length(robot, opts.duration)
    check_table_duration(robot, opts.controller, opts.duration)
    if opts.plant == "mujoco":
        from ahcgen.simulate.mujoco_plant import check_supported

        check_supported(load_robot(robot))


def _report_failure(robot: str, exc, csv_path, plot, as_json) -> None:
    """A run that stopped: its reason on stderr, where the partial time series went, the
    figure and the JSON summary up to the failure."""
    import json

    click.echo(f"ahcgen: {robot}: {exc}", err=True)
    if csv_path:
        click.echo(f"ahcgen: the time series up to the failure is in {csv_path} "
                   f"({exc.result.summary.get('ticks', 0)} rows)", err=True)
    if plot and exc.result.summary.get("ticks", 0) > 1:
        _plot(robot, exc.result, plot)
    if as_json:
        click.echo(json.dumps(exc.summary(), indent=2))


def _plot(robot: str, result, path: str) -> None:
    """The figure, or one ``--plot`` line when the file cannot be written."""
    from ahcgen.errors import InputError
    from ahcgen.simulate.plots import plot_result

    try:
        plot_result(result, path)
    except OSError as exc:
        raise InputError(robot, "--plot", f"cannot write {path!r}: {exc.strerror or exc}") from None


def check_run_length(robot: str, duration) -> None:
    """--duration within MAX_DURATION and at most MAX_TICKS control ticks (README, "Input
    limits"): the recorded run grows with its length; refused before any build."""
    from ahcgen.description.load import MAX_DURATION, MAX_TICKS, load_robot
    from ahcgen.errors import InputError

    if duration is None:
        return
    if duration > MAX_DURATION:
        raise InputError(robot, "--duration", f"{duration:g} s is out of range (<= {MAX_DURATION:g} s)")
    dt = load_robot(robot).trajectory.dt
    ticks = duration / dt + 1
    if ticks > MAX_TICKS:
        raise InputError(robot, "--duration", f"{ticks:.6g} ticks (duration/dt + 1 at dt = {dt:g} s) exceed "
                                              f"the limit of {MAX_TICKS} ticks")


def parse_plant_numbers(robot: str, items, plant: str = "rigid") -> dict:
    """--set NAME=VALUE items -> {name: value}, each checked against the robot (exit 2)."""
    from ahcgen.description.load import load_robot
    from ahcgen.errors import InputError
    from ahcgen.simulate import overrides

    if not items:
        return {}
    spec = load_robot(robot)
    out = {}
    for text in items:
        name, sep, value = text.partition("=")
        try:
            number = float(value)
        except ValueError:
            sep = ""
        if not sep:
            raise InputError(robot, "--set", f"expected NAME=VALUE with VALUE a number, got {text!r}")
        overrides.check(spec, name.strip(), number)
        overrides.check_plant(spec, name.strip(), plant)
        out[name.strip()] = number
    return out


def check_table_duration(robot: str, controller: str, duration) -> None:
    """A table-driven controller cannot run past its table: refuse before any build."""
    from ahcgen.controllers import BY_CLI_NAME
    from ahcgen.description.load import load_robot
    from ahcgen.errors import InputError

    if duration is None or not BY_CLI_NAME[controller].uses_table:
        return
    tr = load_robot(robot).trajectory
    if int(round(duration / tr.dt)) > tr.n_ticks - 1:
        raise InputError(robot, "--duration", f"{duration} s runs past the table ({tr.duration:g} s, "
                         f"{tr.n_ticks} ticks); the table controller needs a desired trajectory that long")

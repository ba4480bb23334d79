"""`ahcgen sweep`: a robustness campaign, many runs of `ahcgen simulate` over ranges of its
options and of the plant's numbers, on Dask (docs/sweep.md); `ahcgen sweep --report DIR`
summarizes one.

Exit codes: 0 the campaign ran (runs that diverged are rows, not failures); 2 bad input."""
from __future__ import annotations

import click

from ahcgen.controllers import CONTROLLERS
from ahcgen.sweep.design import DESIGNS


@click.command("sweep")
@click.argument("robot", required=False, type=click.Path())  # the loader checks it (one-line error)
@click.option("--controller", type=click.Choice([c.cli_name for c in CONTROLLERS]), default=None)
@click.option("--plant", type=click.Choice(["rigid", "mujoco"]), default="rigid", show_default=True)
@click.option("--force-law", type=click.Choice(["paper", "integral"]), default=None,
              help="Build the controller for this force law [default: robot.yaml's].")
@click.option("--backend", type=click.Choice(["python", "c"]), default="python", show_default=True)
@click.option("--force-feedback", type=click.Choice(["algebraic", "delayed"]), default="algebraic", show_default=True)
@click.option("--duration", type=float, default=None, help="Seconds per run [default: the trajectory's].")
@click.option("--vary", "varies", multiple=True, metavar="NAME=LO:HI[:log|:grid|:loggrid]",
              help="An input and its range (repeatable); NAME: param-scale, initial-error, force-noise, kf, "
                   "substeps, gain.<K>, contact.stiffness, contact.damping_ratio, contact.friction, "
                   "joint.<NAME>.viscous|coulomb|armature, payload.mass.")
@click.option("--set", "constants", multiple=True, metavar="NAME=VALUE",
              help="A constant of every run (the names of --vary), e.g. --set param-scale=1.")
@click.option("--design", type=click.Choice(DESIGNS), default="random", show_default=True,
              help="random: independent uniform (log-uniform) draws; lhs: a Latin hypercube.")
@click.option("--samples", type=click.IntRange(1, 1_000_000), default=None,
              help="Points of the random/LHS design (with only grid inputs: the levels per input).")
@click.option("--grid-points", type=click.IntRange(1, 1000), default=None,
              help="Levels of each :grid input [default: 5, or --samples when every input is a grid].")
@click.option("--seed", type=click.IntRange(0, 2**31 - 1), default=0, show_default=True,
              help="Seed of the design and of the runs' noise seeds.")
@click.option("--scheduler", default=None, metavar="tcp://HOST:8786",
              help="An existing Dask scheduler [default: a LocalCluster, one worker process per core].")
@click.option("--workers", type=click.IntRange(1, 1024), default=None,
              help="LocalCluster only: the number of worker processes [default: the cores].")
@click.option("--resume", is_flag=True, help="Continue the campaign in -o: run only the points without a row.")
@click.option("-o", "--outdir", type=click.Path(file_okay=False), default=None, help="The campaign's folder.")
@click.option("--report", "report_dir", type=click.Path(file_okay=False), default=None,
              help="Summarize the campaign in this folder (no runs).")
@click.option("--plot", type=click.Path(dir_okay=False), default=None,
              help="Write the campaign's figure (metrics against inputs, histograms).")
@click.option("--worst", type=click.IntRange(0, 1000), default=5, show_default=True, help="Worst runs listed.")
@click.option("--worst-by", default=None, metavar="COLUMN",
              help="Rank runs by this metric (largest worst) [default: q2_err.final_over_initial].")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
def sweep_cmd(robot, controller, plant, force_law, backend, force_feedback, duration, varies, constants, design,
              samples, grid_points, seed, scheduler, workers, resume, outdir, report_dir, plot, worst, worst_by,
              quiet):
    """Robustness campaign: ROBOT.yaml under --vary'd options and plant numbers, on Dask."""
    from ahcgen.errors import InputError

    for module in (("pyarrow",) if report_dir is not None else ("pyarrow", "distributed")):
        try:
            __import__(module)
        except ImportError:
            raise InputError(robot or report_dir or "sweep", "sweep", f"needs the {module} package: "
                             f"pip install 'ahcgen[sweep]'") from None
    if report_dir is not None:
        if robot or outdir:
            raise InputError("sweep", "--report", "takes only the campaign's folder (and --plot, --worst, --worst-by)")
        return _report(report_dir, plot, worst, worst_by)
    if robot is None:
        raise InputError("sweep", "ROBOT", "missing ROBOT.yaml (or --report DIR)")
    if controller is None:
        raise InputError(robot, "--controller", "missing (one of " + ", ".join(c.cli_name for c in CONTROLLERS) + ")")
    if outdir is None:
        raise InputError(robot, "-o", "missing: the campaign's folder")
    campaign, the_plan, shipped_args = set_up_campaign(robot, controller, plant, force_law, backend, force_feedback,
                                              duration, varies, constants, design, samples, grid_points, seed)
    if plot:
        from ahcgen.commands.checks import check_output_file, figure_formats

        check_output_file(robot, "--plot", plot, figure_formats())
    _run(robot, outdir, campaign, the_plan, shipped_args, scheduler, workers, resume, quiet)
    _report(outdir, plot, worst, worst_by)


def set_up_campaign(robot, controller, plant, force_law, backend, force_feedback, duration, varies, constants, design,
            samples, grid_points, seed):
    """Everything checked before anything runs or is written: (campaign description, plan,
    the shared options)."""
    import os

    from ahcgen.commands.checks import check_c_compiler
    from ahcgen.commands.simulate import check_table_duration
    from ahcgen.description.load import load_robot, with_force_law
    from ahcgen.errors import InputError
    from ahcgen.simulate import overrides
    from ahcgen.sweep.design import parse_set, parse_vary, plan

    spec = load_robot(robot)
    if force_law is not None:
        spec = with_force_law(spec, force_law)
    names = overrides.plant_names(spec)
    vary = [parse_vary(t, robot, names) for t in varies]
    if not vary:
        raise InputError(robot, "--vary", "a campaign needs at least one --vary NAME=LO:HI")
    sets = dict(parse_set(t, robot, names) for t in constants)
    seen = set()
    for v in vary:
        if v.name in seen or v.name in sets:
            raise InputError(robot, "--vary", f"{v.name} is given twice (--vary and --set name each input once)")
        seen.add(v.name)
    if samples is None and any(not v.is_grid for v in vary):
        raise InputError(robot, "--samples", "missing: the number of points of the design")
    base = {"controller": controller, "backend": backend, "duration": duration, "force_feedback": force_feedback,
            "plant": plant, "force_law": force_law}
    for key, v in [("--set", None)] + [("--vary", v) for v in vary]:
        for value in ((v.lo, v.hi) if v is not None else (None,)):
            point = dict(sets) | ({v.name: value} if v is not None else {})
            try:
                _check_point(robot, spec, base, point, force_law)
            except InputError as exc:
                what = v.text() if v is not None else " ".join(constants)
                raise InputError(robot, key, f"{what}: {exc.key}: {exc.problem}") from None
    if plant == "mujoco":
        from ahcgen.simulate.mujoco_plant import check_supported

        check_supported(spec)
    if backend == "c":
        check_c_compiler(robot)
    check_table_duration(robot, controller, duration)
    try:
        the_plan = plan(vary, design, samples or 1, seed, grid_points)
    except ValueError as exc:
        raise InputError(robot, "--samples", str(exc)) from None
    campaign = {"robot": os.path.abspath(robot), "robot_name": spec.name, "input_hash": spec.input_hash,
                **base, "force_law": spec.force_law.law, "vary": [v.text() for v in vary],
                "set": {k: sets[k] for k in sorted(sets)}, "design": design, "samples": samples,
                "grid_points": grid_points, "seed": seed, "runs": the_plan["count"]}
    return campaign, the_plan, (spec, base, sets)


def _check_point(robot, spec, base, point, force_law):
    """One point's options and plant numbers, checked as ``ahcgen simulate`` checks them."""
    from ahcgen.commands.checks import check_gain, check_simulation_bounds
    from ahcgen.simulate import overrides
    from ahcgen.sweep.runner import Shipped, options_for

    shipped = Shipped(spec=spec, name=spec.name, files={}, digest="", options=dict(base), plant={})
    opts, plant = options_for(shipped, point, 0)
    opts.validate(robot)
    check_simulation_bounds(robot, opts.initial_error, opts.param_scale, opts.kf)
    for name, value in opts.gains.items():
        check_gain(robot, opts.controller, name, value, spec.force_law.law)
    for name, value in plant.items():
        overrides.check(spec, name, value, key=name)
        overrides.check_plant(spec, name, opts.plant, key=name)


def _run(robot, outdir, campaign, the_plan, shipped_args, scheduler, workers, resume, quiet):
    import sys
    from contextlib import ExitStack

    from tqdm import tqdm

    from ahcgen.commands.checks import check_writable_dir
    from ahcgen.errors import InputError
    from ahcgen.simulate.setup import prepare
    from ahcgen.sweep import store
    from ahcgen.sweep.engine import client_for, run_points
    from ahcgen.sweep.runner import ship

    check_writable_dir(robot, "-o", outdir)
    resuming = store.has_campaign(outdir)
    if resuming and not resume:
        raise InputError(robot, "-o", f"{outdir} holds a campaign already; --resume continues it "
                                      f"(or choose another folder)")
    if resuming:
        old = store.read_campaign(outdir)
        diff = [k for k in campaign if k != "robot" and old.get(k) != campaign[k]]
        if diff:
            raise InputError(robot, "--resume", f"{outdir} holds another campaign (it differs in: {', '.join(diff)})")
    echo = (lambda m: None) if quiet else (lambda m: click.echo(f"ahcgen: {m}", err=True))
    spec, base, sets = shipped_args
    # the package first: a build that fails leaves no campaign folder behind
    _, _, directory = prepare(robot, backend=base["backend"], progress=echo, force_law=base["force_law"])
    with ExitStack() as stack:
        try:
            client = stack.enter_context(client_for(scheduler, workers))
        except OSError as exc:
            raise InputError(robot, "--scheduler", f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
        if resuming:
            done = store.finished_runs(outdir)
        else:
            store.create(outdir, campaign, the_plan)
            done = set()
        points = [p for p in store.read_plan(outdir) if p["run"] not in done]
        shipped = ship(spec, directory, base, sets)
        echo(f"{len(done)} of {campaign['runs']} runs already in {outdir}; running {len(points)}" if done
             else f"running {len(points)} runs into {outdir}")
        if not points:
            return
        bar = tqdm(total=campaign["runs"], initial=len(done), file=sys.stderr, unit="run", disable=quiet or None,
                   desc=f"{spec.name} sweep", mininterval=0.5)
        stack.callback(bar.close)
        writer = store.RowWriter(outdir)
        stack.callback(writer.close)  # a killed or interrupted campaign keeps every finished row
        run_points(client, shipped, points, writer.add, bar.update)


def _report(directory, plot, worst, worst_by):
    from ahcgen.errors import InputError
    from ahcgen.sweep import report, store

    if not store.has_campaign(directory):
        raise InputError(str(directory), "--report", "no campaign here (no campaign.json)")
    campaign = store.read_campaign(directory)
    rows = store.read_rows(directory)
    if worst_by is not None and worst_by not in rows.column_names:
        raise InputError(str(directory), "--worst-by", f"no column {worst_by!r} in the rows")
    click.echo(report.summary_text(campaign, rows, worst=worst, worst_by=worst_by))
    if plot:
        from ahcgen.commands.checks import check_output_file, figure_formats

        check_output_file(str(directory), "--plot", plot, figure_formats())
        report.plot_campaign(campaign, rows, plot)
        click.echo(f"ahcgen: wrote {plot}", err=True)

"""`ahcgen flops`: operation counts per control tick of the three formulations, for one
robot or (``--sweep N``) for families of n-joint chains, n = 2..N."""
from __future__ import annotations

import json
import sys

import click


def _fail(ctx: click.Context, message: str) -> None:
    click.echo(f"ahcgen: error: flops: {message}", err=True)
    ctx.exit(2)


@click.command("flops")
@click.argument("robot", required=False, type=click.Path())  # the loader checks it (one-line error)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--sweep", "sweep_n", type=int, default=None, metavar="N",
              help="Count chains of n = 2..N joints (spatial and planar families) instead of ROBOT.")
@click.option("--plot", "plot_file", type=click.Path(dir_okay=False), default=None,
              help="With --sweep: save a log-log PNG of operations per tick against n.")
@click.option("--no-stages", is_flag=True, help="Skip the stage split (faster for large robots).")
@click.pass_context
def flops_cmd(ctx, robot, as_json, sweep_n, plot_file, no_stages):
    """Operation counts per control tick for each formulation (lagrange, table, newton_euler)."""
    if sweep_n is not None:
        if robot is not None:
            _fail(ctx, "give either ROBOT.yaml or --sweep N, not both")
        if sweep_n < 2:
            _fail(ctx, f"--sweep: N must be at least 2, got {sweep_n}")
        from ..description.load import MAX_JOINTS

        if sweep_n > MAX_JOINTS:  # README, "Input limits": the robots' own bound
            _fail(ctx, f"--sweep: N = {sweep_n} exceeds the limit of {MAX_JOINTS} joints")
        from .. import flops

        rows = flops.sweep(sweep_n, progress=lambda msg: click.echo(f"ahcgen: {msg}", err=True))
        fits = flops.fit(rows)
        if plot_file:
            flops.plot(rows, plot_file)
        if as_json:
            doc = {"sweep": [r.as_json() | {"family": r.family} for r in rows],
                   "fit": fits, "seconds": round(sum(r.seconds for r in rows), 2)}
            for r in doc["sweep"]:
                r.pop("notes")
            doc["notes"] = flops.NOTES
            click.echo(json.dumps(doc, indent=2, sort_keys=True))
        else:
            click.echo(flops.format_sweep(rows, fits))
            if plot_file:
                click.echo(f"\nplot: {plot_file}")
        return
    if plot_file:
        _fail(ctx, "--plot needs --sweep N")
    if robot is None:
        _fail(ctx, "give ROBOT.yaml or --sweep N")
    from .. import flops
    from ..description.load import load_robot

    spec = load_robot(robot)  # InputError -> one line, exit 2 (ahcgen.cli)
    counts = flops.count_spec(spec, stages=not no_stages, c_check=True)
    if as_json:
        click.echo(json.dumps(counts.as_json(), indent=2))
    else:
        click.echo(flops.format_counts(counts))
    sys.stdout.flush()

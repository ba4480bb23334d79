"""Command line: ``ahcgen build | flops | simulate | sweep | cache``.  Parses arguments and calls down.

Exit codes: 0 success; 1 a check failed; 2 bad input (one line naming file, key, problem)."""
from __future__ import annotations

import os
import sys

# Every linear-algebra problem of a build is small (the base-parameter least squares is a
# few hundred rows): BLAS threads only cost here, up to 40x on a busy machine.  Set before
# numpy loads; an explicit setting in the environment wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import click

from .errors import InputError


class _Group(click.Group):
    """Turn every InputError into its one line and exit code 2, without a traceback."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except InputError as exc:
            click.echo(f"ahcgen: error: {exc}", err=True)
            ctx.exit(2)
        except click.UsageError as exc:  # click's own multi-line usage errors, as one line
            param = getattr(exc, "param", None)
            key = (param.opts[0] if getattr(param, "opts", None) else getattr(param, "name", None)) or "usage"
            command = exc.ctx.command_path if exc.ctx is not None else "ahcgen"
            message = " ".join(exc.format_message().split())  # click lays choices out on lines of their own
            click.echo(f"ahcgen: error: {InputError(command, key, message)}", err=True)
            ctx.exit(2)
        except RecursionError:  # a last line of defence: the limits should prevent it
            click.echo("ahcgen: error: input nested too deeply to process", err=True)
            ctx.exit(2)


@click.group(cls=_Group)
@click.version_option(package_name="ahcgen")
def main() -> None:
    """Adaptive hybrid position/force controllers for constrained robots (Jean & Fu 1993)."""


@main.command("build")
@click.argument("robot", type=click.Path())  # the loader says "not a regular file" in its own format
@click.option("-o", "--outdir", default="generated", show_default=True, type=click.Path(file_okay=False),
              help="Write OUTDIR/<name>/.")
@click.option("--check", is_flag=True, help="Build in memory and diff against OUTDIR/<name>; exit 1 if stale.")
@click.option("-q", "--quiet", is_flag=True, help="No progress messages.")
@click.option("--allow-limits", is_flag=True,
              help="Build even when the desired trajectory crosses a joint limit (a warning instead of exit 2).")
def build_cmd(robot: str, outdir: str, check: bool, quiet: bool, allow_limits: bool) -> None:
    """Derive and emit everything for ROBOT.yaml into OUTDIR/<name>/."""
    from .build import _quiet, build_file, progress_to_stderr
    from .commands.checks import check_writable_dir
    from .commands.limits import enforce_trajectory_limits

    if not outdir.strip():  # '' would silently mean the current folder
        raise InputError(robot, "-o", "empty folder name (write -o . for the current folder)")
    if not check:
        check_writable_dir(robot, "-o", outdir)
    try:
        result, diff = build_file(robot, outdir, check=check, progress=_quiet if quiet else progress_to_stderr,
                                  before_build=lambda spec: enforce_trajectory_limits(spec, allow_limits))
    except OSError as exc:  # e.g. the disk filled up while writing: the old output is kept
        raise InputError(robot, "-o", f"cannot write into {outdir!r}: {exc.strerror or exc}") from None
    name = result.spec.name
    if check:
        if diff:
            sys.stdout.writelines(diff)
            click.echo(f"ahcgen: {outdir}/{name} is stale; rebuild with: ahcgen build {robot} -o {outdir}", err=True)
            sys.exit(1)
        click.echo(f"ahcgen: {outdir}/{name} is up to date", err=True)
        return
    if not quiet:
        table = result.table.size if result.table is not None else 0
        per_s = table / max(result.spec.trajectory.duration, 1e-300)
        click.echo(f"ahcgen: table.bin {table / 1e6:.2f} MB ({per_s / 1e6:.3f} MB per second of trajectory "
                   f"at dt = {result.spec.trajectory.dt:g} s)", err=True)
        click.echo(f"ahcgen: wrote {outdir}/{name}/ ({len(result.files)} files)", err=True)


def _register() -> None:
    from .commands.cache import cache_cmd
    from .commands.flops import flops_cmd
    from .commands.simulate import simulate_cmd
    from .commands.sweep import sweep_cmd

    main.add_command(cache_cmd)
    main.add_command(flops_cmd)
    main.add_command(simulate_cmd)
    main.add_command(sweep_cmd)


_register()

if __name__ == "__main__":
    main()

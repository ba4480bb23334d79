"""`ahcgen flops`: operation counts per control tick (placeholder, being written)."""
import click


@click.command("flops")
@click.argument("robot", required=False, type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def flops_cmd(robot, as_json):
    """Operation counts per control tick for each formulation."""
    raise click.ClickException("not implemented yet")

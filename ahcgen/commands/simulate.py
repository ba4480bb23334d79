"""`ahcgen simulate`: closed loop on the true constrained plant (placeholder, being written)."""
import click


@click.command("simulate")
@click.argument("robot", type=click.Path(dir_okay=False))
@click.option("--controller", type=click.Choice(["lagrange", "table", "newton-euler"]), required=True)
def simulate_cmd(robot, controller):
    """Closed loop on the true constrained plant."""
    raise click.ClickException("not implemented yet")

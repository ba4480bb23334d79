"""`ahcgen cache list | clear | prune`: show and remove the cached compiled libraries and
simulate's builds (ahcgen/cache.py: where they live, the size limit, least recently used
first)."""
from __future__ import annotations

import json

import click


@click.group("cache")
def cache_cmd() -> None:
    """Show or remove the cached compiled C libraries and simulate's builds."""


@cache_cmd.command("list")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def list_cmd(as_json: bool) -> None:
    """The cache entries, least recently used first, with their sizes and the limit."""
    from ahcgen import cache

    found, lim = cache.entries(), cache.limit()
    total = sum(e.size for e in found)
    if as_json:
        click.echo(json.dumps({
            "library_root": str(cache.library_root()), "simulate_root": str(cache.simulate_root()),
            "limit_bytes": lim, "total_bytes": total,
            "entries": [{"kind": e.kind, "path": str(e.path), "bytes": e.size, "last_used": e.used} for e in found],
        }, indent=2))
        return
    click.echo(f"compiled libraries: {cache.library_root()}")
    click.echo(f"simulate's builds:  {cache.simulate_root()}")
    for e in found:
        click.echo(f"  {e.kind:8s}  {cache.human(e.size):>9s}  {cache.age(e.used):>12s}  {e.path}")
    click.echo(f"{len(found)} entries, {cache.human(total)} of "
               + (f"{cache.human(lim)} ($AHCGEN_CACHE_LIMIT)" if lim > 0 else "no limit ($AHCGEN_CACHE_LIMIT=0)"))


@cache_cmd.command("clear")
def clear_cmd() -> None:
    """Remove every entry (they are rebuilt on their next use)."""
    from ahcgen import cache

    gone = cache.clear()
    click.echo(f"removed {len(gone)} entries, {cache.human(sum(e.size for e in gone))}")


@cache_cmd.command("prune")
def prune_cmd() -> None:
    """Remove the least recently used entries until the cache fits its limit."""
    from ahcgen import cache

    gone = cache.prune()
    click.echo(f"removed {len(gone)} entries, {cache.human(sum(e.size for e in gone))}")

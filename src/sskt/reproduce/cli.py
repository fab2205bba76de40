"""``sskt reproduce <recipe>|all [--quick|--full] --out DIR``: reproduce the paper's figures and tables."""

from __future__ import annotations

import click

from .core import SIZES


@click.command("reproduce", context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("recipe", required=False, default=None)
@click.option("--quick", "quick", is_flag=True, help="CI size (default): small N, short runs.")
@click.option("--full", "full", is_flag=True, help="Paper size (long).")
@click.option("--tiny", "tiny", is_flag=True, hidden=True, help="Test size (smaller than quick).")
@click.option("--out", "out", default="out/reproduce", show_default=True, type=click.Path(file_okay=False),
              help="Output folder: one sub-folder per recipe, the shared DEM cache _dem/, and the report.")
@click.option("--force", is_flag=True, help="Re-run recipes whose result.json exists (DEM runs stay cached).")
@click.option("--list", "list_", is_flag=True, help="List the recipes and exit.")
@click.option("--progress/--no-progress", default=False, help="Show DEM progress bars.")
@click.option("--g0", "g0", type=click.Choice(["torquato", "chialvo-sundaresan"]), default=None,
              help="g0 the shear recipes (table2, fig7) show first; the verdicts under both appear side by side "
                   "[default: torquato].")
@click.option("--jobs", type=click.IntRange(min=1), default=None,
              help="DEM runs side by side, in worker processes of CPUs/jobs threads each [default: one per CPU].")
def reproduce(recipe, quick, full, tiny, out, force, list_, progress, g0, jobs):
    """Run a recipe (fig1 ... fig9, table2, h-exact, corrected) or 'all', writing figures, CSVs, cases,
    result.json, and for 'all' the report (report.html, report.md, report.json) with one row per claim of the
    paper."""
    from .core import RECIPES
    from .runner import recipe_ids

    sizes = [name for name, on in (("quick", quick), ("full", full), ("tiny", tiny)) if on]
    if len(sizes) > 1:  # one size per invocation: the last flag must not silently win
        raise click.UsageError(f"--{' and --'.join(sizes)} are one size each: give one of --quick, --full")
    size = sizes[0] if sizes else "quick"

    ids = recipe_ids()
    if list_ or recipe is None:
        for rid in ids:
            click.echo(f"{rid:<10} {RECIPES[rid].title}")
        if recipe is None and not list_:
            click.echo("\nusage: sskt reproduce RECIPE|all [--quick|--full] [--out DIR]")
        return
    assert size in SIZES
    if recipe != "all" and recipe not in ids:  # refused before the output folder is made
        raise click.BadParameter(f"{recipe!r} is unknown: choose one of {', '.join(ids)} or 'all'", param_hint="RECIPE")
    from .._validate import writable_folder

    writable_folder(out)
    from ..dem.run.files import FolderBusy, FolderLock

    try:  # two reproductions in one OUT would make the same DEM runs and write the same result.json
        lock = FolderLock(out)
    except FolderBusy as exc:
        holder = exc.args[0].partition("(pid ")[2].partition(")")[0]
        raise FolderBusy(f"--out {out} is in use by another sskt reproduce{f' (pid {holder})' if holder else ''}: "
                         "wait for it to end, or choose another --out") from None
    try:
        _run(recipe, ids, size, out, force, progress, g0, jobs)
    finally:
        lock.release()


def _run(recipe, ids, size, out, force, progress, g0, jobs):
    """The recipe (or all of them) into ``out``, which this process holds."""
    from .report import claims_text
    from .runner import run_all, run_recipe

    log = lambda msg: click.echo(msg, err=True)  # noqa: E731  (progress on stderr, tables on stdout)
    options = {"g0": g0} if g0 else {}
    if recipe == "all":
        results = run_all(out, size, force=force, progress=progress, log=log, options=options, jobs=jobs)
        click.echo(claims_text(results))
        failed = [rid for rid, res in results.items() if res.get("status") == "error"]
        if failed:  # a claim that does not hold is a result; a recipe that crashed is a failure
            raise click.ClickException(f"recipes failed: {', '.join(failed)} (see {out}/<recipe>/result.json)")
        return
    res = run_recipe(recipe, out, size, force=force, progress=progress, log=log, options=options, jobs=jobs)
    if recipe == "fig9":
        from .cooling import fig9_table

        click.echo(fig9_table(res))
        click.echo("")
    elif recipe == "table2":
        from .shear import table2_text

        click.echo(table2_text(res))
        click.echo("")
    elif recipe == "corrected":
        from .corrected import corrected_table

        click.echo(corrected_table(res))
        click.echo("")
    click.echo(claims_text({recipe: res}))
    for m in res.get("missing", []):
        click.echo(f"missing: {m}")
    figs = ", ".join(f"{out}/{recipe}/{f}" for f in res.get("figures", []))
    click.echo(f"\nwrote {figs or 'no figure'} and {out}/{recipe}/result.json")
    if res.get("status") == "error":  # as for 'all': a recipe that crashed is a failure
        raise click.ClickException(f"recipe {recipe} failed (see {out}/{recipe}/result.json)")

"""`omniclone data recipe PLAN.yaml`: what a tracker data recipe selects, and the mix it results in."""

from __future__ import annotations

import json


def register(subparsers) -> None:
    parser = subparsers.add_parser("data", help="training data: preview a tracker data recipe", description="Training-data tools.")
    sub = parser.add_subparsers(dest="data_command", metavar="ACTION", title="actions")
    parser.set_defaults(handler=lambda args: parser.print_help() or 2)
    recipe = sub.add_parser(
        "recipe",
        help="print the segments a recipe selects or rejects, and the resulting category mix",
        description="Load a tracker data recipe (recipes/tracker/*.yaml), cut and filter its motions, sort them "
        "into standing / stable / dynamic, and print the selection and the sampling mix training would use.",
    )
    recipe.add_argument("plan", metavar="PLAN.yaml", help="recipe file")
    recipe.add_argument("--summary", action="store_true", help="only the mix, not every segment")
    recipe.add_argument("--json", action="store_true", help="print the selection as JSON")
    recipe.set_defaults(handler=_recipe)


def _recipe(args) -> int:
    from omniclone.commands import CommandError
    from omniclone.motion.recipe import RecipeError, build_library, format_library, load_recipe
    from omniclone.motion.sources import SourceUnavailableError

    try:
        plan = load_recipe(args.plan)
        library = build_library(plan, progress=not args.json)
    except (RecipeError, FileNotFoundError, SourceUnavailableError, ValueError) as exc:
        raise CommandError(str(exc)) from exc
    if args.json:
        out = {
            "recipe": plan.name,
            "target_mix": plan.mix,
            "mix": library.mix(),
            "seconds": library.durations(),
            "selected": [{"segment": e.clip.name, "category": e.category, "seconds": e.clip.duration, "weight": e.weight, "source": e.source} for e in library.entries],
            "rejected": [{"source": r.source, "start_s": r.start_s, "seconds": r.duration_s, "reason": r.reason} for r in library.rejected],
            "notes": library.notes,
        }
        print(json.dumps(out, indent=2))
    else:
        print(format_library(library, plan, verbose=not args.summary))
    return 0

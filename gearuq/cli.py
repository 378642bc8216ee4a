"""Command-line interface: ``python -m gearuq COMMAND`` (``gearuq COMMAND`` when installed).

Exit statuses: 0 all samples ok; 3 completed with failed or invalid samples
(recorded in the archive); 2 bad input (study file, arguments, a folder or a
scheduler that cannot be used, archive mismatch); 4 a damaged archive (``verify``
found a mismatch, or an archive is unreadable or does not match its hashes);
1 internal error. Every argument is checked before anything is written.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import textwrap
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path

from .study.errors import (
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_OK,
    EXIT_VERIFY,
    ArchiveCorrupt,
    ArchiveError,
    StudyError,
    UsageError,
)

#: The most worker processes --workers accepts (as [execution] workers; gearuq.study.schedulers.MAX_WORKERS).
MAX_WORKERS = 4096

EXAMPLES = {
    "run": "python -m gearuq run studies/sobol.toml --out results\n"
           "  python -m gearuq run studies/sobol.toml --resume          # after an interruption\n"
           "  python -m gearuq run studies/sobol.toml --resume-or-start # resume it, or start it if there is none\n"
           "  python -m gearuq run studies/sobol.toml --extend          # double N, reuse every sample\n"
           "  python -m gearuq run studies/sobol.toml --scheduler tcp://10.0.0.5:8786",
    "validate": "python -m gearuq validate studies/sobol.toml",
    "plan": "python -m gearuq plan studies/sobol.toml             # evaluations, time and size before a run\n"
            "  python -m gearuq plan studies/user.toml --pilot     # also time a user model (runs its code)",
    "show": "python -m gearuq show results/sobol.zarr",
    "analyse": "python -m gearuq analyse results/sobol.zarr --set analysis.confidence_level=0.8\n"
               "  python -m gearuq analyse results/sobol.zarr --set analysis.transform.imf1_max=log\n"
               "  python -m gearuq analyse results/sobol.zarr --set analysis.second_opinion=cvm",
    "export": "python -m gearuq export results/sobol.zarr --format csv --out exported/",
    "verify": "python -m gearuq verify results/sobol.zarr",
    "report": "python -m gearuq report results/sobol.zarr            # -> results/report/sobol/index.html\n"
              "  python -m gearuq report results/paper.zarr --out reports/paper",
    "schema": "python -m gearuq schema > study.schema.json   # the JSON Schema of a study file, for an editor\n"
              "  python -m gearuq schema --markdown              # the key tables of docs/study-file.md",
    "params": "python -m gearuq params            # every model parameter\n"
              "  python -m gearuq params --outputs  # every output of the gear chain\n"
              "  python -m gearuq params --markdown # the tables of docs/model-reference.md",
}


def _examples(cmd: str) -> str:
    return "example:\n  " + EXAMPLES[cmd]


# ----------------------------------------------------------------------------------------------------------------

#: parameter group -> its title in the terminal and in Markdown (docs/model-reference.md)
PARAMETER_GROUPS = {
    "pair": ("Gear pair (fixed per study, set under [model])", "Gear pair (fixed per study, set under `[model]`)"),
    "settings": ("Model settings (fixed per study, set under [model])",
                 "Model settings (fixed per study, set under `[model]`)"),
    "sample": ("Per-sample parameters (study inputs under [inputs.NAME], or fixed under [model])",
               "Per-sample parameters (study inputs, or fixed under `[model]`)"),
}


def _parameter_rows(group: str) -> list[tuple[str, str, str, str, str, str, str]]:
    """(name, symbol, unit, default, valid range, source, meaning) of each parameter of ``group``."""
    from .physics.params import parameter_table

    rows = []
    for r in parameter_table():
        if r.group == group:
            default = "-" if r.default is None else (f"{r.default:g}" if isinstance(r.default, float)
                                                     else str(r.default))
            rows.append((r.name, r.symbol, r.unit, default, r.range_text(), r.source, r.description))
    return rows


def _output_rows() -> list[tuple[str, str, str, str, str | None]]:
    """(name, unit, dimensions, definition, series) of each output of the gear chain."""
    from .physics.chain import OUTPUTS

    return [(name, o.unit, ", ".join(("sample",) + o.dims), o.long_name, o.series) for name, o in OUTPUTS.items()]


def _markdown_tables(outputs: bool) -> str:
    """The parameter (or output) tables as Markdown, as embedded in docs/model-reference.md."""

    def cell(text: object) -> str:
        return str(text).replace("|", "\\|")

    lines: list[str] = []
    if outputs:
        lines += ["| output | unit | dimensions | definition |", "|---|---|---|---|"]
        for name, unit, dims, definition, series in _output_rows():
            kind = f" (series `{series}`)" if series else ""
            lines.append(f"| `{name}` | {cell(unit)} | {dims} | {cell(definition)}{kind} |")
        return "\n".join(lines) + "\n"
    for group, (_, title) in PARAMETER_GROUPS.items():
        lines += ["", f"**{title}**", "", "| name | symbol | unit | default | valid range | source | meaning |",
                  "|---|---|---|---|---|---|---|"]
        for name, *rest in _parameter_rows(group):
            lines.append(f"| `{name}` | " + " | ".join(cell(c) for c in rest) + " |")
    return "\n".join(lines).lstrip("\n") + "\n"


def _cmd_params(args: argparse.Namespace) -> int:
    if args.markdown:
        print(_markdown_tables(args.outputs), end="")
        return EXIT_OK
    if args.outputs:
        print(f"{'output':<28}{'unit':<6}{'dims':<22}definition")
        for name, unit, dims, definition, series in _output_rows():
            kind = f" [series '{series}']" if series else ""
            print(f"{name:<28}{unit:<6}{dims:<22}{definition}{kind}")
        return EXIT_OK
    for group, (title, _) in PARAMETER_GROUPS.items():
        print(f"\n{title}")
        print(f"  {'name':<32}{'symbol':<10}{'unit':<9}{'default':<14}{'range':<56}source")
        for name, symbol, unit, default, rng, source, _meaning in _parameter_rows(group):
            print(f"  {name:<32}{symbol:<10}{unit:<9}{default:<14}{rng:<56}{source}")
    return EXIT_OK


def _cmd_schema(args: argparse.Namespace) -> int:
    from .study.schema.render import json_schema_text, markdown_tables

    print(markdown_tables() if args.markdown else json_schema_text(), end="")
    return EXIT_OK


def _cmd_validate(args: argparse.Namespace) -> int:
    from .study.schema import load_study

    study = load_study(args.study)
    rounds = ""
    if study.design == "sobol" and study.analysis.has_budget:
        budget = study.analysis.max_evaluations
        rounds = (f"; then rounds doubling N until every S1/ST half-width <= {study.analysis.target_halfwidth:g}"
                  + (f", up to {budget} evaluations" if budget else "")
                  + (f", within {study.analysis.max_wall_time:g} s" if study.analysis.max_wall_time else ""))
    joint = "".join(f"; group {g}: {j.describe()}" for g, j in study.joints.items())
    print(f"{args.study}: ok; design {study.design!r}, {study.n_evaluations} evaluations{rounds} "
          f"({len(study.varying)} varying inputs, factors: {', '.join(study.factors)}{joint}; "
          f"max_evaluations {study.execution.max_evaluations})")
    return EXIT_OK


def _cmd_plan(args: argparse.Namespace) -> int:
    from .study.plan import plan_study
    from .study.schema import load_study

    study = load_study(args.study)
    plan = plan_study(study, pilot=args.pilot, workers=args.workers, scheduler=args.scheduler)
    for warning in plan.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    print(f"{args.study}: design {study.design!r}, factors {', '.join(study.factors)}")
    for line in plan.lines():
        print(f"  {line}")
    return EXIT_OK


def _cmd_run(args: argparse.Namespace) -> int:
    from .study.run import execute_study
    from .study.schema import load_study

    study = load_study(args.study)
    command = "python -m gearuq " + " ".join(shlex.quote(a) for a in (args._argv or []))
    summary = execute_study(study, out=args.out, scheduler=args.scheduler, workers=args.workers,
                            resume=args.resume, extend=args.extend, force=args.force, quiet=args.quiet,
                            command=command, resume_or_start=args.resume_or_start)
    c = summary.counts
    if not args.quiet:
        print(f"{summary.path}: {c['ok']} ok, {c['failed']} failed, {c['invalid']} invalid, {c['pending']} pending; "
              f"{summary.evaluated} evaluated in {summary.seconds:.1f} s", file=sys.stderr)
        for note in summary.notes:
            print(f"  note: {note}", file=sys.stderr)
    if not args.quiet:
        from .study.show import show

        show(summary.path, sys.stdout)
    if args.report:
        from .study.report import make_report

        index = make_report(summary.path, quiet=args.quiet)
        if not args.quiet:
            print(f"report: {index}", file=sys.stderr)
    return summary.exit_status


def _cmd_report(args: argparse.Namespace) -> int:
    from .study.report import make_report

    index = make_report(Path(args.archive), Path(args.out) if args.out else None, quiet=args.quiet)
    print(index)
    return EXIT_OK


def _cmd_show(args: argparse.Namespace) -> int:
    from .study.show import show

    show(Path(args.archive), sys.stdout)
    return EXIT_OK


def _cmd_analyse(args: argparse.Namespace) -> int:
    from .study.run import reanalyse
    from .study.sensitivity.store import parse_settings

    changes = parse_settings(args.set or [])
    command = "python -m gearuq " + " ".join(shlex.quote(a) for a in (args._argv or []))
    result = reanalyse(Path(args.archive), changes, command=command)
    if not args.quiet:
        for note in result.notes:
            print(f"  note: {note}", file=sys.stderr)
        from .study.show import show

        show(Path(args.archive), sys.stdout)
    return EXIT_OK


def _cmd_verify(args: argparse.Namespace) -> int:
    from .study.errors import display_key
    from .study.verify import iter_lines, verify_archive

    report = verify_archive(Path(args.archive))
    for line in iter_lines(report):
        print(display_key(line), file=sys.stderr)
    verdict = "ok" if report.ok else f"{len(report.mismatches)} mismatch(es)"
    print(f"{args.archive}: {verdict}; {report.chunks_checked} chunks checked ({report.chunks_pending} pending), "
          f"{report.indices_checked} index values recomputed")
    return EXIT_OK if report.ok else EXIT_VERIFY


def _cmd_export(args: argparse.Namespace) -> int:
    from .study.export import export

    for path in export(Path(args.archive), args.format, Path(args.out) if args.out else None):
        print(path)
    return EXIT_OK


def _one_line(err: BaseException) -> str:
    from .study.errors import display_key

    return display_key(" ".join(str(err).split("\n")))


COMMANDS: dict[str, tuple[Callable[[argparse.Namespace], int], str]] = {
    "run": (_cmd_run, "run a study file into a resumable zarr archive, then show the ranking"),
    "validate": (_cmd_validate, "check a study file without running anything; print the evaluations it needs"),
    "plan": (_cmd_plan, "estimate a run's evaluations, chunks, wall time (from a timed pilot batch) and archive size "
                        "(runs a user model only with --pilot)"),
    "show": (_cmd_show, "print an archive's summary and ranking (read-only)"),
    "analyse": (_cmd_analyse, "recompute and store an archive's indices under changed [analysis] settings, without "
                              "evaluating anything"),
    "export": (_cmd_export, "write an archive as netCDF or CSV for other tools (read-only)"),
    "report": (_cmd_report, "write figures and a self-contained HTML report of an archive (read-only)"),
    "verify": (_cmd_verify, "check an archive's hashes, design, provenance and indices against its study; exit 4 on "
                            "any mismatch (read-only)"),
    "params": (_cmd_params, "list every model parameter (or output) with unit, default, range and source"),
    "schema": (_cmd_schema, "print the JSON Schema of a study file (for editors) or the key tables of the docs"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gearuq", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Uncertainty quantification of gear tooth-surface roughness, wear and vibration.",
        epilog=textwrap.dedent("""\
            exit status: 0 ok; 3 completed with failed or invalid samples; 2 bad input (a study file, an argument,
            a folder, a scheduler); 4 a damaged archive or a verify mismatch; 1 internal error
            docs: docs/tutorial.md, docs/study-file.md, docs/model-reference.md, docs/archive-format.md"""))
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def add(name: str) -> argparse.ArgumentParser:
        func, help_text = COMMANDS[name]
        p = sub.add_parser(name, help=help_text, description=help_text, epilog=_examples(name),
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        p.set_defaults(func=func)
        return p

    p = add("run")
    p.add_argument("study", help="study file (TOML)")
    p.add_argument("--out", default="results", help="folder of the archive OUT/NAME.zarr (default: results)")
    p.add_argument("--scheduler", help="'local', 'synchronous' or an existing Dask scheduler's address "
                                       "(default: [execution] scheduler)")
    p.add_argument("--workers", type=_workers, help=f"local worker processes, 1 to {MAX_WORKERS} (default: "
                                                      "[execution] workers, else one per core)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--resume", action="store_true", help="continue an interrupted run (the archive must exist; "
                                                            "the hashes of what it keeps are checked first)")
    mode.add_argument("--resume-or-start", action="store_true", help="resume the archive if it exists, else start it")
    mode.add_argument("--extend", action="store_true", help="double N of a sobol study, reusing every sample (or "
                                                            "complete an extension that was cut off)")
    p.add_argument("--force", action="store_true", help="replace an existing archive (or resume across versions)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.add_argument("--report", action="store_true", help="also write the HTML report (into report/NAME/ beside the "
                                                          "archive)")
    add("validate").add_argument("study", help="study file (TOML)")
    p = add("plan")
    p.add_argument("study", help="study file (TOML)")
    p.add_argument("--pilot", type=_pilot, nargs="?", const=0, default=None, metavar="N",
                   help="time a pilot batch of the study's own design in this process: always for the gear chain, "
                        "only with this option for a user model (it runs the model's code); N samples per batch "
                        "(default: as many as fit in about 2 s)")
    p.add_argument("--workers", type=_workers, help=f"workers to plan for, 1 to {MAX_WORKERS} (default: [execution] "
                                                      "workers)")
    p.add_argument("--scheduler", help="scheduler to plan for (default: [execution] scheduler)")
    add("show").add_argument("archive", help="archive folder NAME.zarr")
    p = add("analyse")
    p.add_argument("archive", help="archive folder NAME.zarr")
    p.add_argument("--set", action="append", metavar="analysis.KEY=VALUE",
                   help="change an [analysis] key (repeatable; VALUE as in TOML, e.g. 0.8, true, \"log\"); "
                        "analysis.transform.OUTPUT=log changes one output's transform")
    p.add_argument("--quiet", action="store_true", help="do not print the summary")
    p = add("export")
    p.add_argument("archive", help="archive folder NAME.zarr")
    p.add_argument("--format", choices=("netcdf", "csv"), required=True,
                   help="netcdf: one NAME.nc file (netCDF-3); csv: NAME_samples.csv and NAME_indices.csv")
    p.add_argument("--out", help="output folder (default: beside the archive)")
    p = add("report")
    p.add_argument("archive", help="archive folder NAME.zarr")
    p.add_argument("--out", help="report folder (default: report/NAME/ beside the archive NAME.zarr)")
    p.add_argument("--quiet", action="store_true", help="no progress messages")
    add("verify").add_argument("archive", help="archive folder NAME.zarr")
    p = add("schema")
    p.add_argument("--markdown", action="store_true", help="print the key tables (as in docs/study-file.md)")
    p = add("params")
    p.add_argument("--outputs", action="store_true", help="list the outputs instead of the parameters")
    p.add_argument("--markdown", action="store_true", help="print Markdown tables (as in docs/model-reference.md)")
    return parser


def _workers(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer (1 to {MAX_WORKERS})") from None
    if not 1 <= value <= MAX_WORKERS:
        raise argparse.ArgumentTypeError(f"{value} is outside 1 to {MAX_WORKERS}")
    return value


def _pilot(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer (1 to 100000)") from None
    if not 1 <= value <= 100_000:
        raise argparse.ArgumentTypeError(f"{value} is outside 1 to 100000")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    for i, arg in enumerate(argv):
        if "\x00" in arg:  # no path, name or number holds one; the operating system refuses it in paths
            print(f"gearuq: argument {i + 1} ({arg!r}) contains a NUL character", file=sys.stderr)
            return EXIT_BAD_INPUT
    parser = build_parser()
    args = parser.parse_args(argv)  # exits with status 2 on bad arguments
    args._argv = argv
    try:
        return args.func(args)
    except StudyError as err:
        print(err, file=sys.stderr)
        return EXIT_BAD_INPUT
    except ArchiveCorrupt as err:
        print(f"gearuq {args.command}: {_one_line(err)}", file=sys.stderr)
        return EXIT_VERIFY
    except (ArchiveError, UsageError) as err:
        print(f"gearuq {args.command}: {_one_line(err)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as err:  # the environment: a full disk, a read-only or missing folder, ...
        where = f"{err.filename}: " if err.filename else ""
        print(f"gearuq {args.command}: {where}{err.strerror or err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return EXIT_OK
    except Exception:  # noqa: BLE001 - last resort: an internal error, reported as such
        print(f"gearuq {args.command}: internal error (please report it):", file=sys.stderr)
        traceback.print_exc()
        return EXIT_INTERNAL

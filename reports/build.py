"""Regenerate the committed reports: ``python reports/build.py`` from the repository root (or anywhere).

Runs ``studies/paper.toml`` (the paper's Ra x N grid, a few seconds) and
``studies/sobol.toml`` (the main job, about 35 s on 2 cores) into
``results/reports/`` (replacing earlier archives there, never the main job's
``results/sobol.zarr``), then writes their reports into ``reports/paper/`` and
``reports/sobol/``. ``--only paper`` or ``--only sobol`` rebuilds one of them.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # also works from a clone whose gearuq is not installed
    sys.path.insert(0, str(ROOT))

from gearuq.study.report import make_report  # noqa: E402
from gearuq.study.run import execute_study  # noqa: E402

#: report folder name -> study file, relative to the repository root
REPORTS = {"paper": "studies/paper.toml", "sobol": "studies/sobol.toml"}
WORK = "results/reports"


def build(names: list[str], work: str = WORK) -> list[Path]:
    """Run each named study into ``work`` (quiet, replacing its archive) and write its report; return the pages."""
    os.chdir(ROOT)  # relative paths in the reports (archive, study file) stay machine-independent
    pages = []
    for name in names:
        t0 = time.perf_counter()
        summary = execute_study(REPORTS[name], out=work, force=True, quiet=True, command="python reports/build.py")
        archive = Path(os.path.relpath(summary.path, ROOT))
        t1 = time.perf_counter()
        page = make_report(archive, Path("reports") / name, quiet=True)
        c = summary.counts
        print(f"{name}: {c['ok']} ok, {c['invalid']} invalid, {c['failed']} failed samples; study {t1 - t0:.1f} s, "
              f"report {time.perf_counter() - t1:.1f} s -> {page}")
        pages.append(page)
    return pages


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=sorted(REPORTS), action="append", help="rebuild only this report")
    parser.add_argument("--work", default=WORK, help=f"folder of the archives (default: {WORK})")
    args = parser.parse_args(argv)
    build(args.only or list(REPORTS), args.work)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

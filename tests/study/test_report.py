"""The HTML report: built from small archives, every figure referenced and labelled, rendered in headless Chromium."""

import hashlib
import json
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from gearuq.cli import main
from gearuq.study.archive import Archive
from gearuq.study.errors import ArchiveError
from gearuq.study.report import make_report
from gearuq.study.run import run_study

from .. import _timing
from .conftest import user_study_text

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-background-networking", "--disable-gpu", "--no-first-run",
                  "--disable-component-update", "--disable-sync")

GRID_STUDY = """\
[study]
name = "grid_small"
design = "grid"
seed = 3

[model]
preset = "paper"

[inputs.Ra]
values = [0.4, 3.2]
group = "roughness"

[inputs.meshing_count]
values = [0.0, 1.0e8]
group = "wear"

[outputs]
names = ["vibration_max", "vibration_rms", "imf1_max", "wear_depth_max_pinion", "tvms_mean", "profile_error_max",
         "imf_centre_frequency"]
series = ["time", "spectrum", "wear", "modes", "tvms"]

[execution]
scheduler = "synchronous"
chunk_size = 4
"""


# Reports are expensive (a few seconds of matplotlib each): build each once per session, check it many times.
_BUILT: dict[str, dict] = {}


def _snapshot(folder: Path) -> dict[str, str]:
    """Relative path -> sha256 of every file under ``folder`` (to prove the archive is not written)."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _build(key: str, study: Path, out: Path, archive_name: str) -> dict:
    if key not in _BUILT:
        run_study(study, out=out, quiet=True)
        archive = out / archive_name
        before = _snapshot(archive)
        index = make_report(archive, quiet=True)
        _BUILT[key] = {"index": index, "archive": archive, "before": before, "after": _snapshot(archive)}
    return _BUILT[key]


@pytest.fixture
def sobol_report(small_sobol, tmp_path):
    return _build("sobol", small_sobol(name="small_report", samples=8, second="true"), tmp_path / "res",
                  "small_report.zarr")


@pytest.fixture
def grid_report(write_study, tmp_path):
    return _build("grid", write_study(GRID_STUDY, "grid_small.toml"), tmp_path / "res", "grid_small.zarr")


class _Images(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.images: list[str] = []
        self.links: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.images.append(a["src"])
        elif tag == "a" and a.get("href", "").startswith("figures/"):
            self.links.append(a["href"])


def _check_page(index: Path) -> list[dict]:
    """Every figure file is on the page and every image on the page exists; return the figure registry."""
    parser = _Images()
    parser.feed(index.read_text(encoding="utf-8"))
    folder = index.parent
    on_disk = {str(p.relative_to(folder)) for p in (folder / "figures").iterdir()}
    referenced = set(parser.images) | set(parser.links)
    assert on_disk and on_disk == referenced, (on_disk ^ referenced)
    for src in parser.images:
        assert src.endswith(".png") and (folder / src).is_file()
    registry = json.loads((folder / "figures.json").read_text(encoding="utf-8"))
    assert {r["png"] for r in registry} == set(parser.images)
    assert {r["svg"] for r in registry} | {r["png"] for r in registry} == on_disk
    return registry


def _check_figures(index: Path, registry: list[dict]) -> None:
    """Every figure has a title and labelled axes, and neither its PNG nor its SVG is blank or huge."""
    import matplotlib.image as mpimg

    for rec in registry:
        assert rec["title"] and rec["caption"], rec["name"]
        assert rec["axes"], f"{rec['name']}: no axes recorded"
        for ax in rec["axes"]:
            assert ax["xlabel"].strip() and ax["ylabel"].strip(), (rec["name"], ax)
            assert ax.get("zlabel", "x").strip(), (rec["name"], ax)
        img = mpimg.imread(index.parent / rec["png"])
        assert img.ndim == 3 and min(img.shape[:2]) > 200, rec["name"]
        assert float(np.var(img[..., :3])) > 1e-4, f"{rec['name']}: blank PNG"
        svg = (index.parent / rec["svg"]).read_text(encoding="utf-8")
        assert svg.lstrip().startswith("<?xml") and "<svg" in svg and len(svg) < 1_500_000, rec["name"]


@pytest.mark.slow
def test_sobol_report_has_every_section_and_never_writes_the_archive(sobol_report):
    index = sobol_report["index"]
    assert index == sobol_report["archive"].parent / "report" / sobol_report["archive"].stem / "index.html"
    assert sobol_report["before"] == sobol_report["after"], "the report wrote into the archive"
    page = index.read_text(encoding="utf-8")
    for text in ("Study summary", "Provenance", "small_report", "[study]", "Versions", "Sensitivity analysis",
                 "P(first)", "ST interval", "Ranking at a glance", "Outputs against inputs", "Output distributions",
                 "Failed and invalid samples"):
        assert text in page, text
    assert "The paper's figures" not in page  # a Sobol' study has no paper series
    names = {r["name"] for r in json.loads((index.parent / "figures.json").read_text())}
    for out in ("vibration_max", "wear_depth_max", "tvms_mean"):
        assert {f"sobol_{out}", f"sobol_s2_{out}", f"sobol_convergence_{out}", f"scatter_{out}"} <= names
    assert {"sobol_overview", "histograms"} <= names


@pytest.mark.slow
def test_sobol_report_figures_are_referenced_labelled_and_not_blank(sobol_report):
    index = sobol_report["index"]
    _check_figures(index, _check_page(index))


@pytest.mark.slow
def test_grid_report_reproduces_the_paper_figures_with_claims(grid_report):
    index = grid_report["index"]
    assert grid_report["before"] == grid_report["after"], "the report wrote into the archive"
    registry = _check_page(index)
    _check_figures(index, registry)
    names = {r["name"] for r in registry}
    for name in ("paper_fig01_wm_surface", "paper_fig05_wear_coefficient", "paper_fig07_wear_vs_roughness",
                 "paper_fig08_wear_vs_meshing_count", "paper_fig10_contact_stiffness", "paper_fig12_tvms_vs_roughness",
                 "paper_fig13_tvms_vs_wear", "paper_fig15_profile_error", "paper_fig16_response_fine",
                 "paper_fig17_response_rough", "paper_fig18_vibration_indices", "paper_fig19_spectra",
                 "paper_fig20_vmd", "paper_fig21_imf1_max"):
        assert name in names, name
    page = index.read_text(encoding="utf-8")
    assert "computed by the physics layer at report time, not a study output" in page
    assert "Claims table" in page and "paper contradicts itself" in page and "not reproduced" in page
    # Ra 3.2 at N = 1e8 puts the paper's linear mesh in tension: shown, flagged, and its error listed
    ds = Archive.open(grid_report["archive"]).dataset()
    bad = np.nonzero(ds["status"].values == 3)[0]
    assert bad.size >= 1
    assert "invalid sample(s)" in page and "mesh in tension" in page
    claims = (index.parent / "claims.md").read_text(encoding="utf-8")
    assert "| Fig 7 | Max wear depth of Ra3.2 is close to 0.04 mm. |" in claims
    assert re.search(r"0\.04\d\d mm \(pinion root", claims)


def test_report_refuses_a_folder_that_is_not_an_archive(tmp_path):
    fake = tmp_path / "x.zarr"
    fake.mkdir()
    with pytest.raises(ArchiveError, match="not a gearuq archive"):
        make_report(fake)


@pytest.mark.slow
@pytest.mark.parametrize("design, model", [("lhs", "flaky"), ("morris", "counting")])
def test_cli_report_of_moments_and_morris_studies_lists_failed_samples(write_study, tmp_path, capsys, design,
                                                                      model):
    samples = 32 if design == "lhs" else 8
    path = write_study(user_study_text(name=f"u_{design}", design=design, samples=samples, model=model,
                                       outputs='["y"]', chunk=4, resamples=50),
                       f"u_{design}.toml")
    run_study(path, out=tmp_path / "res", quiet=True)
    archive = tmp_path / "res" / f"u_{design}.zarr"
    with pytest.raises(ArchiveError, match="inside the archive"):
        make_report(archive, archive / "report")
    assert main(["report", str(archive), "--out", str(tmp_path / "rep"), "--quiet"]) == 0
    index = Path(capsys.readouterr().out.strip())
    assert index == tmp_path / "rep" / "index.html"
    registry = _check_page(index)
    _check_figures(index, registry)
    names = {r["name"] for r in registry}
    page = index.read_text(encoding="utf-8")
    if design == "lhs":
        assert {"quantiles", "spearman", "scatter_y", "histograms"} <= names
        assert "x1 above 0.9 breaks this model" in page  # the failed samples, with their error
    else:
        assert "morris_y" in names and "μ*" in page


# -- headless Chromium ----------------------------------------------------------------------------------------

def _chromium() -> str:
    if Path(CHROMIUM).is_file() and os.access(CHROMIUM, os.X_OK):
        return CHROMIUM
    if os.environ.get("GEARUQ_REQUIRE_CHROMIUM") == "1":
        pytest.fail(f"{CHROMIUM} is missing and GEARUQ_REQUIRE_CHROMIUM=1 (install it: apt-get install chromium)")
    pytest.skip(f"{CHROMIUM} is not installed")


def _run_chromium(binary: str, profile: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([binary, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args], capture_output=True,
                          text=True, timeout=_timing.bound(80))


@pytest.mark.slow
@pytest.mark.parametrize("which", ["sobol", "grid"])
def test_report_renders_in_headless_chromium(which, request, tmp_path):
    binary = _chromium()
    built = request.getfixturevalue(f"{which}_report")
    url = built["index"].resolve().as_uri()
    res = _run_chromium(binary, tmp_path / "profile", "--enable-logging=stderr", "--v=0",
                        "--virtual-time-budget=15000", "--dump-dom", url)
    assert res.returncode == 0, res.stderr[-2000:]
    body = re.search(r"<body([^>]*)>", res.stdout)
    assert body, res.stdout[:500]
    attrs = dict(re.findall(r'(data-[a-z-]+)="([^"]*)"', body.group(1)))
    assert attrs.get("data-ready") == "1", attrs
    total = int(attrs["data-images-total"])
    n_figures = len(json.loads((built["index"].parent / "figures.json").read_text()))
    assert total == n_figures > 0
    assert int(attrs["data-images-loaded"]) == total, attrs
    assert attrs["data-errors"] == "0", attrs
    # the page logs nothing: any console message (error, warning or uncaught exception) is a failure
    console = [line for line in res.stderr.splitlines() if ":CONSOLE" in line or "Uncaught" in line]
    assert not console, console
    shot = tmp_path / "screenshot.png"
    res = _run_chromium(binary, tmp_path / "profile2", f"--screenshot={shot}", "--window-size=1280,2000",
                        "--hide-scrollbars", "--virtual-time-budget=15000", url)
    assert res.returncode == 0 and shot.is_file(), res.stderr[-2000:]
    import matplotlib.image as mpimg

    img = mpimg.imread(shot)
    assert img.shape[:2] == (2000, 1280)
    assert float(np.var(img[..., :3])) > 1e-3, "blank screenshot"
    keep = os.environ.get("GEARUQ_KEEP_SCREENSHOTS")
    if keep:
        shutil.copy(shot, Path(keep) / f"report_{which}.png")

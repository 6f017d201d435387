"""The examples run headless and double as smoke tests."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


#: The quick start's length: it must stay a quick start [lines].
QUICKSTART_MAX_LINES = 20


def run_example(script: str, *args: str) -> subprocess.CompletedProcess:
    """Run ``examples/<script>`` headless with ``args``; it must exit 0."""
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / script), *args],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    return proc


def test_quickstart_solves_verifies_and_plots(tmp_path: Path) -> None:
    script = ROOT / "examples" / "quickstart.py"
    assert len(script.read_text(encoding="utf-8").splitlines()) <= QUICKSTART_MAX_LINES
    out = tmp_path / "figures"
    proc = run_example("quickstart.py", "--out", str(out))
    assert "converged True, verified True" in proc.stderr
    names = sorted(p.name for p in out.iterdir())
    stems = ("angles", "path", "torques", "velocities")
    assert names == sorted(f"{s}.{e}" for s in stems for e in ("png", "svg"))
    assert (out / "path.png").read_bytes().startswith(b"\x89PNG")


def test_reproduce_paper_quick(tmp_path: Path) -> None:
    out = tmp_path / "R.md"
    run_example("reproduce_paper.py", "--quick", "--out", str(out))
    text = out.read_text()
    assert "single rigid link" in text and "closed form" in text
    # the table rows carry our numbers next to the closed forms
    assert "1.2582 kg" in text and "0.9153 s" in text


def test_robust_vs_plain_on_the_single_link(tmp_path: Path) -> None:
    out = tmp_path / "cmp.md"
    run_example("robust_vs_plain.py", "--tasks", "single-link", "--out", str(out))
    rows = [line for line in out.read_text().splitlines() if line.startswith("| `single-link`")]
    assert [r.split("|")[2].strip() for r in rows] == [
        "plain Fig. 1",
        "robust, certified",
        "robust, direct bracketing, certified",
    ]
    # every search verified, and the direct limit (closed form 1.2582 kg) in each row
    assert all(r.rstrip(" |").endswith("yes") and "1.25" in r for r in rows)


def test_gallery_on_one_cheap_task(tmp_path: Path) -> None:
    """The gallery's steps on the single link, coarse: figures, playback, honest captions."""
    out, work = tmp_path / "gallery", tmp_path / "work"
    run_example(
        "gallery.py",
        *("--tasks", "single-link", "--nodes", "20", "--out", str(out), "--work", str(work)),
    )
    for stem in ("single-link-path.png", "single-link-torques.png"):
        data = (out / stem).read_bytes()
        assert data.startswith(b"\x89PNG") and len(data) <= 150_000
    page = (out / "single-link.html").read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>") and "; collision geometry</div>" in page
    captions = (out / "captions.md").read_text(encoding="utf-8")
    assert "### `single-link`" in captions and "m_p = 1.2" in captions
    assert "`single-link.html`" in captions and "(playback: collision geometry)" in captions
    assert "not certified" in captions and "open-loop replay:" in captions
    assert (work / "single-link" / "robot.urdf").is_file()


def test_gallery_from_a_saved_search(tmp_path: Path) -> None:
    """``--results DIR`` draws a saved default search and captions its certificate."""
    from maxload.cli.main import main as maxload_main

    results, out = tmp_path / "results", tmp_path / "gallery"
    assert (
        maxload_main(["solve", "single-link", "--out", str(results / "single-link"), "--no-plot"])
        == 0
    )
    run_example(
        "gallery.py",
        *("--tasks", "single-link", "--results", str(results), "--out", str(out), "--no-html"),
    )
    captions = (out / "captions.md").read_text(encoding="utf-8")
    assert "default search (indirect method" in captions and "m_p = 1.2" in captions
    assert "- certificate: certified against 1.2" in captions
    assert "open-loop replay: passed" in captions
    assert not (out / "single-link.html").exists()
    missing = tmp_path / "empty"
    missing.mkdir()
    argv = ["--tasks", "single-link", "--results", str(missing), "--out", str(out), "--no-html"]
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "gallery.py"), *argv],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode != 0 and "no saved result (summary.json) for single-link" in proc.stderr


def test_case2_section_replaces_only_itself() -> None:
    sys.path.insert(0, str(ROOT / "examples"))
    from case2_pmp import HEADING, replace_section

    old = f"# R\n\n## A\n\na\n\n{HEADING}\n\nold\n\n## B\n\nb\n"
    new = replace_section(old, [HEADING, "", "new", ""])
    assert new == f"# R\n\n## A\n\na\n\n{HEADING}\n\nnew\n\n## B\n\nb\n"
    # appended when the report has no such section yet
    assert replace_section("# R\n", [HEADING, "", "x"]) == f"# R\n\n{HEADING}\n\nx\n"

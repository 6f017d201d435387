"""The real-robot gallery: a figure and a playback page for each real-robot task.

For each task (default: ``ur5-track-gravity``, ``panda-planar-gravity``,
``tiago-planar-gravity``) the gallery draws from one result directory:

* with ``--results DIR``: ``DIR/TASK``, a saved default search (what
  ``maxload solve TASK --out DIR/TASK`` or ``benchmarks/bench_certified.py --save
  DIR`` writes: the indirect method's certified maximum payload, its TPBVP
  solution replayed open loop, and the direct limit it was certified against);
* without it: ``maxload solve TASK --method direct`` is run into a result
  directory under ``--work``: the direct method's maximum payload (one
  collocation NLP, IPOPT) and its open-loop replay, in a minute or so per robot,
  but the NLP's answer alone, not confirmed by the TPBVP, hence not certified.

Then, from the saved result (what ``maxload plot`` and ``maxload html`` read back):

* ``OUT/TASK-path.png`` and ``OUT/TASK-torques.png``: the path of the base and
  the tool with the robot drawn at five instants, and each arm torque between
  its DC-motor bounds (PNG at :data:`GALLERY_DPI` dpi in a palette of
  :data:`PNG_COLORS` colours, so each stays under :data:`MAX_PNG_BYTES`);
* ``OUT/TASK.html`` (unless ``--no-html``): the self-contained meshcat playback
  (``maxload html --geometry collision``), which embeds the robot's collision
  meshes: 1-2 MB per robot, small enough for the repository.  ``--geometry
  visual`` embeds the visual meshes instead (COLLADA, 9-15 MB per robot);
* ``OUT/captions.md``: per task the payload, what was checked and what was not,
  and the size of each file, measured on this run.

Usage::

    python examples/gallery.py [--tasks TASK ...] [--results DIR] [--nodes N]
                               [--out docs/gallery] [--work out/gallery] [--no-html]
                               [--geometry collision|visual]

``--results out/gallery`` redraws from the direct solutions an earlier run left
in ``--work`` (figures, pages and captions, no NLP solved).

Headless.  ``--tasks single-link --nodes 20`` runs in seconds (the smoke test).
"""

from __future__ import annotations

import argparse
import io
import logging
import time
from pathlib import Path

from PIL import Image

from maxload.cli.main import main as maxload_main
from maxload.results import load_result
from maxload.show import plots
from maxload.verification import FINAL_ERROR_TOLERANCE

DEFAULT_TASKS = ("ur5-track-gravity", "panda-planar-gravity", "tiago-planar-gravity")
#: Nodes of the direct method (the README's numbers are at 60).
DEFAULT_NODES = 60
#: Resolution of the gallery's PNG files [dots per inch].
GALLERY_DPI = 90
#: Colours of the gallery's PNG palette (matplotlib's line colours and their antialiasing).
PNG_COLORS = 128
#: Largest PNG meant for the repository [bytes].
MAX_PNG_BYTES = 150_000
#: Robot geometry of the playback pages (``maxload html --geometry``).
DEFAULT_GEOMETRY = "collision"
#: Largest playback page meant for the repository [bytes].
MAX_HTML_BYTES = 2_500_000

log = logging.getLogger("gallery")


def solve(task: str, nodes: int, work: Path) -> Path:
    """``maxload solve TASK --method direct --nodes N --out WORK/TASK``; the result directory."""
    out = work / task
    argv = ["solve", task, "--method", "direct", "--nodes", str(nodes), "--out", str(out)]
    code = maxload_main([*argv, "--no-plot", "--force"])
    if code not in (0, 1):  # 1: solved but not verified, which the caption says
        raise SystemExit(f"maxload solve {task} failed with exit code {code}")
    return out


def figures(result: Path, out: Path) -> list[Path]:
    """The path and torque figures of a saved result, as small PNGs in ``out``."""
    saved = load_result(result)
    traj, task = saved.solution(), saved.task()
    written = []
    for stem, make in (("path", plots.path_figure), ("torques", plots.torques_figure)):
        path = out / f"{saved.task_name}-{stem}.png"
        buffer = io.BytesIO()
        make(traj, task).savefig(buffer, format="png", dpi=GALLERY_DPI)
        image = Image.open(buffer).convert("RGB")
        image.quantize(colors=PNG_COLORS).save(path, format="png", optimize=True)
        written.append(path)
        if path.stat().st_size > MAX_PNG_BYTES:
            log.warning("%s: %d bytes, above %d", path, path.stat().st_size, MAX_PNG_BYTES)
    return written


def playback(result: Path, out: Path, geometry: str = DEFAULT_GEOMETRY) -> Path:
    """``maxload html RESULT -o OUT/TASK.html --geometry GEOMETRY``."""
    page = out / f"{load_result(result).task_name}.html"
    if maxload_main(["html", str(result), "-o", str(page), "--geometry", geometry]) != 0:
        raise SystemExit(f"maxload html {result} failed")
    if geometry == DEFAULT_GEOMETRY and page.stat().st_size > MAX_HTML_BYTES:
        log.warning("%s: %d bytes, above %d", page, page.stat().st_size, MAX_HTML_BYTES)
    return page


def unit(robot, violation: dict) -> str:
    """The unit of a joint-limit excursion: rad or m, rad/s or m/s."""
    model = robot.model
    prismatic = "P" in model.joints[model.getJointId(violation["joint"])].shortname()
    base = "m" if prismatic else "rad"
    return base if violation["quantity"] == "position" else f"{base}/s"


def caption(result: Path, files: list[Path], seconds: float, geometry: str | None = None) -> str:
    """What the gallery says of one task: payload, what was checked, what was not.

    ``seconds`` is this run's wall time for the task, used where the saved
    result records none; ``geometry`` the robot geometry of its playback page.
    """
    saved = load_result(result)
    rec = saved.record
    ver = rec.verification
    lines = [f"### `{saved.task_name}`", ""]
    search = rec.search
    if search is not None:  # a saved search: the indirect method's answer
        lines.append(
            f"- default search (indirect method, {len(rec.probes)} probes, "
            f"{rec.timings.total or seconds:.0f} s wall): "
            + (f"m_p = {rec.payload:.2f} kg" if rec.success else f"no payload ({rec.message})")
            + f" in t_f = {rec.final_time:g} s"
        )
    elif rec.payload is None:
        lines.append(f"- direct method ({rec.nodes} nodes): no payload ({rec.message})")
    else:
        lines.append(
            f"- direct method ({rec.method}, {rec.nodes} nodes): m_p = {rec.payload:.2f} kg "
            f"in t_f = {rec.final_time:g} s (IPOPT, {rec.timings.total or seconds:.0f} s wall)"
        )
    if ver is not None:
        verdict = "passed" if ver.passed else "FAILED"
        segments = int(ver.extra.get("segments") or 1)
        if segments > 1:  # an open-loop unstable arm: judged in segments
            unstable = ver.final_error > FINAL_ERROR_TOLERANCE
            lines.append(
                f"- open-loop replay: {verdict} in {segments} segments (largest segment end "
                f"error {float(ver.extra['segment_error']):.3g}; from x₀ alone it ends "
                f"{ver.final_error:.3g} away"
                + (", beyond the tolerance: the arm is open-loop unstable)" if unstable else ")")
            )
        else:
            lines.append(f"- open-loop replay: {verdict} (final error {ver.final_error:.3g})")
        left = ver.extra.get("joint_limits") or []
        if left:
            robot = saved.task().robot
            worst = ", ".join(
                f"{v['joint']} {v['quantity']} by {v['amount']:.3g} {unit(robot, v)}" for v in left
            )
            lines.append(f"- joint limits left (worst excursion per joint): {worst}")
        elif "joint_limits" in ver.extra:
            lines.append("- joint limits: respected along the motion")
    lines.append(certificate(rec))
    sizes = ", ".join(f"`{f.name}` {f.stat().st_size / 1e3:.0f} kB" for f in files)
    drawn = f" (playback: {geometry} geometry)" if geometry else ""
    lines += [f"- files: {sizes}{drawn}", ""]
    return "\n".join(lines)


def certificate(rec) -> str:
    """The caption's line on the certificate of a saved result."""
    search = rec.search
    if search is None:
        return (
            "- certificate: none (the NLP's answer alone; no TPBVP confirms it, "
            "so it is not certified)"
        )
    if search.direct_payload is None:
        return "- certificate: none (no direct limit to compare with)"
    claim = search.direct_claim or "the direct NLP's limit"
    verdict = "certified" if search.certified else "not certified"
    gap = "" if search.gap_relative is None else f", gap {100 * search.gap_relative:+.1f} %"
    return f"- certificate: {verdict} against {search.direct_payload:.2f} kg ({claim}{gap})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(DEFAULT_TASKS), metavar="TASK")
    parser.add_argument(
        "--results",
        type=Path,
        metavar="DIR",
        help="draw from the saved searches DIR/TASK instead of running the direct method",
    )
    parser.add_argument("--nodes", type=int, default=DEFAULT_NODES)
    parser.add_argument("--out", type=Path, default=Path("docs/gallery"))
    parser.add_argument("--work", type=Path, default=Path("out/gallery"))
    parser.add_argument("--no-html", dest="html", action="store_false")
    parser.add_argument(
        "--geometry",
        choices=("collision", "visual"),
        default=DEFAULT_GEOMETRY,
        help="robot geometry of the playback pages: collision (default, 1-2 MB a page) or "
        "visual (the URDF's visual meshes, 9-15 MB a page)",
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    args.out.mkdir(parents=True, exist_ok=True)
    args.work.mkdir(parents=True, exist_ok=True)
    parts = ["# Gallery captions (written by examples/gallery.py)", ""]
    for task in args.tasks:
        t0 = time.perf_counter()
        if args.results is not None:
            result = args.results / task
            if not (result / "summary.json").is_file():
                raise SystemExit(f"{result}: no saved result (summary.json) for {task}")
        else:
            result = solve(task, args.nodes, args.work)
        seconds = time.perf_counter() - t0
        files = figures(result, args.out)
        if args.html:
            files.append(playback(result, args.out, args.geometry))
        parts.append(caption(result, files, seconds, args.geometry if args.html else None))
        log.info("%s: %s", task, ", ".join(str(f) for f in files))
    (args.out / "captions.md").write_text("\n".join(parts), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

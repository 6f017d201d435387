"""Case 2 with the base drive inside the PMP: the section of REPRODUCTION.md, and its figures.

For ``puma-track`` (W₂ = 0.2) and ``puma-track-w005`` (W₂ = 0.05): the paper's rule
(``base_constraint = "post-check"``, the robust search as in "The paper's cases") and
the default search of ``maxload.max_payload`` with the base force bounded inside the
minimum principle (``"pmp"``, robust, certified, its default direct multistart), one
direct solve from the straight-line guess in the same run (the ratio of the search's
time to it), the multistart's basins, the NLP's limit without the URDF's joint limits
(which the TPBVP does not impose), and the base-force figure (paper Fig. 12(d)) of each
"pmp" solution, written to ``docs/gallery/``.

Usage::

    python examples/case2_pmp.py [--into REPRODUCTION.md] [--figures docs/gallery]

``--into`` replaces this section of an existing report (from its heading to the next
``## ``) and leaves the rest as it is; ``examples/reproduce_paper.py`` writes the same
section when it writes the whole report.  Prints the path it wrote.
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import time
from pathlib import Path

import numpy as np
from PIL import Image

import maxload
from maxload.direct import max_payload_direct
from maxload.search.direct_start import default_direct_starts
from maxload.search.proofs import base_bound_ratio
from maxload.task import task_from_dict, with_base_constraint

HEADING = "## Case 2 with the base drive inside the PMP"
TASKS = ("puma-track", "puma-track-w005")
#: A base force within this fraction of the stall force of its bound counts as on it [1].
ON_BOUND = 1e-6


def _search(task) -> dict:
    t0 = time.perf_counter()
    res = maxload.max_payload(task)
    return {"result": res, "wall": time.perf_counter() - t0}


def _paper_rule(task) -> dict:
    t0 = time.perf_counter()
    res = maxload.max_payload(with_base_constraint(task, "post-check"), certify=False)
    return {"result": res, "wall": time.perf_counter() - t0}


def _on_bound(task, sol) -> tuple[int, int]:
    """Nodes where the base force is on its upper or lower bound, and all nodes."""
    k1 = float(task.base_actuators.k1[0])
    f, up, lo = sol.base_force[0], sol.base_upper[0], sol.base_lower[0]
    on = (np.abs(f - up) <= ON_BOUND * k1) | (np.abs(f - lo) <= ON_BOUND * k1)
    return int(on.sum()), int(f.size)


def _unlimited(task):
    """The task with the direct NLP's joint limits off (the TPBVP imposes none)."""
    off = dataclasses.replace(task.direct, position_limits=False, velocity_limits=False)
    return dataclasses.replace(task, direct=off)


def _penalty(task):
    """The task with its joint limits a penalty of the TPBVP (``[limits] indirect``)."""
    doc = dict(task.document)
    doc["limits"] = {**dict(doc.get("limits") or {}), "indirect": "penalty"}
    return task_from_dict(doc)


def run(figures: Path | None) -> dict:
    """Every figure of the section (solves everything; minutes on puma-track)."""
    out: dict = {"tasks": {}}
    for name in TASKS:
        task = maxload.load_task(name)
        t0 = time.perf_counter()
        one = max_payload_direct(task)
        t_one = time.perf_counter() - t0
        pmp = _search(task)
        paper = _paper_rule(task)
        row = {"task": task, "one": one, "t_one": t_one, "pmp": pmp, "paper": paper}
        sol = pmp["result"].solution
        if sol is not None:
            row["on_bound"] = _on_bound(task, sol)
            row["ratio"] = base_bound_ratio(task, sol)
            if figures is not None:
                from maxload.show.plots import base_force_figure

                fig = base_force_figure(sol, task)
                if fig is not None:
                    figures.mkdir(parents=True, exist_ok=True)
                    path = figures / f"{name}-pmp-base-force.png"
                    buffer = io.BytesIO()  # as examples/gallery.py: 90 dpi, a small palette
                    fig.savefig(buffer, format="png", dpi=90)
                    image = Image.open(buffer).convert("RGB")
                    image.quantize(colors=128).save(path, format="png", optimize=True)
                    row["figure"] = path
        out["tasks"][name] = row
    task = maxload.load_task(TASKS[0])
    out["penalty"] = _search(_penalty(task))
    k = default_direct_starts(task)
    # the search's own direct limit may be a warm re-solve of the best optimum (no record)
    t0 = time.perf_counter()
    best = max_payload_direct(task, starts=k)
    out["multistart"] = {"result": best, "wall": time.perf_counter() - t0}
    t0 = time.perf_counter()
    free = max_payload_direct(_unlimited(task), starts=k)
    out["unlimited"] = {"result": free, "wall": time.perf_counter() - t0, "k": k}
    return out


def _kg(x: float | None, digits: int = 4) -> str:
    return "—" if x is None or not np.isfinite(x) else f"{x:.{digits}g} kg"


def section(data: dict, root: Path | None = None) -> list[str]:
    """The Markdown lines of the section from :func:`run`'s figures."""
    rows = data["tasks"]
    lines = [
        HEADING,
        "",
        "Written by `examples/case2_pmp.py` (also by `examples/reproduce_paper.py`). The "
        "paper's rule checks the track force after solving (`base_constraint = "
        '"post-check"`, the figures of "The paper\'s cases" above); the package\'s default '
        'bounds it inside the minimum principle (`"pmp"`: at every instant the torques '
        "minimise the Hamiltonian subject to the arm's DC-motor bounds *and* the track "
        "force's, a mixed control–state constraint), and `maxload.max_payload` searches with "
        "its default direct multistart for such a task (k = "
        f"{default_direct_starts(rows[TASKS[0]]['task'])} guesses of the direct NLP; the "
        "certificate compares with the best of them). The direct time is one solve from the "
        "straight-line guess in the same run.",
        "",
        "| task | W₂ | rule | payload | bracket [kg] | probes | time | one direct solve | "
        "ratio | direct limit | certified |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, row in rows.items():
        w2 = float(np.diag(row["task"].W2)[0])
        for rule, key in (("post-check (paper)", "paper"), ("pmp (default)", "pmp")):
            res, wall = row[key]["result"], row[key]["wall"]
            lo, hi = res.bracket
            proved = " (proved)" if res.bracket_proved else ""
            direct = "—"
            if res.direct_payload is not None:
                direct = f"{res.direct_payload:.4g} kg (best of {res.direct_starts})"
                if res.direct_starts == 1:
                    direct = f"{res.direct_payload:.4g} kg (one local optimum)"
            cert = {True: "yes", False: "no"}.get(res.certified, "not run")
            ratio = f"{wall / row['t_one']:.0f}" if key == "pmp" else "—"
            lines.append(
                f"| `{name}` | {w2:g} | {rule} | {_kg(res.payload)} | [{lo:.4g}, {hi:.4g}"
                f"{proved}] | {len(res.history)} | {wall:.1f} s | {row['t_one']:.2f} s "
                f"({row['one'].payload:.4g} kg) | {ratio} | {direct} | {cert} |"
            )
    pen = data.get("penalty")
    if pen is not None:
        res, wall = pen["result"], pen["wall"]
        lo, hi = res.bracket
        proved = " (proved)" if res.bracket_proved else ""
        cert = {True: "yes", False: "no"}.get(res.certified, "not run")
        first = rows[TASKS[0]]
        lines.append(
            f"| `{TASKS[0]}` | {float(np.diag(first['task'].W2)[0]):g} | pmp, joint limits as "
            f"a penalty | {_kg(res.payload)} | [{lo:.4g}, {hi:.4g}{proved}] | "
            f"{len(res.history)} | {wall:.1f} s | {first['t_one']:.2f} s "
            f"({first['one'].payload:.4g} kg) | {wall / first['t_one']:.0f} | "
            f"{_kg(res.direct_payload)} (best of {res.direct_starts}) | {cert} |"
        )
    pmp = [rows[n]["pmp"]["result"].payload for n in TASKS]
    paper = [rows[n]["paper"]["result"].payload for n in TASKS]
    e = rows[TASKS[0]]["task"].search.accuracy
    spread = abs(pmp[0] - pmp[1])
    agree = "agree" if spread <= e else "do not agree"
    lines += [
        "",
        f"With the bound inside the PMP the two weightings {agree} within the search "
        f"accuracy e = {e:g} kg ({_kg(pmp[0])} and {_kg(pmp[1])}, difference "
        f"{spread:.3g} kg); under the paper's rule they differ by "
        f"{abs(paper[0] - paper[1]):.3g} kg ({_kg(paper[0])} and {_kg(paper[1])}).",
        "",
    ]
    first = rows[TASKS[0]]
    res = first["pmp"]["result"]
    multi = data["multistart"]["result"]
    ms = multi.multistart
    if ms is not None:
        basins = ", ".join(f"{b:.4g}" for b in ms.basins("coarse"))
        lines += [
            f"**The multistart direct limit.** On `{TASKS[0]}` the best of {ms.starts} starts "
            f"(seed {ms.seed}, in this process) is {multi.payload:.4f} kg from the start "
            f"{ms.best!r}, against {first['one'].payload:.4f} kg from the straight line "
            f"alone; the screening on {ms.coarse_nodes} nodes found the basins {basins} kg. "
            f"Multistart {ms.time:.1f} s, against {first['t_one']:.2f} s for one solve.",
            "",
        ]
    fold = ""
    if ms is not None:
        q = np.degrees(multi.q)
        q0, qf = np.degrees(first["task"].x0[:3]), np.degrees(first["task"].xf[:3])
        fold = (
            f" (the best one takes joint 2 to {q[1].max():.0f}° between boundary values of "
            f"{q0[1]:.0f}° and {qf[1]:.0f}°, and joint 3 to {q[2].min():.0f}° between "
            f"{q0[2]:.0f}° and {qf[2]:.0f}°)"
        )
    free = data["unlimited"]
    sol = res.solution
    excursions = ""
    if res.verification is not None and res.verification.joint_limits:
        v = max(res.verification.joint_limits, key=lambda x: x.amount)
        excursions = (
            f"; the reported TPBVP motion takes {v.joint} to {abs(v.value):.3g} rad/s against "
            f"its URDF limit {abs(v.limit):.3g} rad/s"
        )
    lines += [
        "**Joint limits.** The direct NLP imposes the URDF's joint limits by default (here "
        "the speed limits, which are the motors' no-load speeds); the TPBVP does not (the "
        "paper's problem has none), and the verification only reports them"
        f"{excursions}. Without the limits the best of {free['k']} starts is "
        f"{free['result'].payload:.4f} kg ({free['wall']:.1f} s). So the direct limit in the "
        "table, and the proof of the bracket's upper end, hold for the arm within its "
        "speed limits; for the paper's problem without them the direct method finds more.",
        "",
    ]
    if res.gap_cause == "joint limits":
        lines[-1:-1] = [
            "The search therefore does not certify the pmp answer against that limit: the two "
            "methods answer different problems (its message names the joints it leaves)."
        ]
    if pen is not None:
        p = pen["result"]
        word = "certified" if p.certified else f"not certified ({p.gap_cause})"
        lines[-1:-1] = [
            f'With the limits a penalty of the TPBVP (`[limits] indirect = "penalty"`) its '
            f"answer is {_kg(p.payload)}, {word} against {_kg(p.direct_payload)} "
            f"({100 * (p.gap_relative or 0.0):+.2f} %) in {pen['wall']:.0f} s."
        ]
    if sol is not None and "on_bound" in first:
        on, n = first["on_bound"]
        lines += [
            f"**The track force of the pmp solution** (`{TASKS[0]}` at {res.payload:.4g} kg, "
            f"paper Fig. 12(d)) rides its bound at {on} of {n} mesh nodes; its largest ratio to "
            f"the bound is {first['ratio']:.7f}.",
            "",
        ]
        for name in TASKS:
            path = rows[name].get("figure")
            if path is not None:
                shown = Path(path)
                if root is not None:
                    try:
                        shown = shown.resolve().relative_to(root.resolve())
                    except ValueError:
                        pass
                lines.append(f"![{name}, pmp: base force and its bound]({shown.as_posix()})")
        lines.append("")
    lines += [
        "**Why the paper's rule depends on W₂ and the PMP bound does not.** A payload is "
        "feasible when some motion meets the boundary states (Eq. 12–13), the arm's "
        "DC-motor bounds (Eq. 24) and the track force's bound; the cost (Eq. 26: W₂ weighs "
        "the velocities, R the torques) only chooses among those motions. With the bound "
        "inside the PMP the TPBVP minimises the cost over exactly that set, so it has a "
        "solution whenever the set is not empty, and the largest such payload is a property "
        "of the set alone: W₂ changes which motion is reported, not the limit (the two "
        "rows agree to the search's accuracy). Under the post-check the TPBVP minimises the "
        "cost without the track force and the search then checks it: a payload passes only "
        "when the *cost-optimal* motion happens to keep the force within its bound, and that "
        "motion, so the figure, moves with W₂.",
        "",
        "**Why the direct NLP has several local optima.** The maximum-payload NLP is not "
        "convex (the dynamics are nonlinear in q, the bounds of Eq. 24 depend on v) and "
        "IPOPT is a local method: it ends in the basin its guess starts in. On this arm the "
        "track force is the reaction of the arm's motion on the carriage, and different "
        "foldings of the arm keep it on its bound; each is a local optimum, and a guess "
        "near the straight line between the boundary configurations does not reach the "
        f"folded ones{fold}. The TPBVP, a local Newton method too, converges only in the "
        "basin of its guess, which is why the search's direct guesses start from the best "
        "optimum's motion.",
        "",
    ]
    return lines


def replace_section(text: str, lines: list[str]) -> str:
    """``text`` with this section replaced (or appended when it has none)."""
    body = "\n".join(lines).rstrip("\n") + "\n"
    start = text.find(HEADING)
    if start < 0:
        return text.rstrip("\n") + "\n\n" + body
    end = text.find("\n## ", start + len(HEADING))
    tail = "" if end < 0 else text[end + 1 :]
    return text[:start] + body + ("\n" + tail if tail else "")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--into", default="REPRODUCTION.md", help="report whose section to replace")
    ap.add_argument("--figures", default="docs/gallery", help="directory of the figures")
    args = ap.parse_args(argv)
    target = Path(args.into)
    lines = section(run(Path(args.figures)), root=target.resolve().parent)
    old = target.read_text(encoding="utf-8") if target.exists() else ""
    target.write_text(replace_section(old, lines), encoding="utf-8")
    print(target)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

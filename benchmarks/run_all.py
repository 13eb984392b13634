"""Run every benchmark and write the speed-against-error report ``bench-out/benchmarks.md``.

Usage::

    python -m benchmarks.run_all            # everything (about 28 minutes on an idle 2-core machine)
    python -m benchmarks.run_all --quick    # smaller cases
    python -m benchmarks.run_all --only dem --only synth
    python -m benchmarks.run_all --index docs/benchmarks.md   # the record's index page

Each ``benchmarks/bench_*.py`` module has ``main(quick) -> str`` that prints and returns a
markdown section, written to ``bench-out/benchmarks/NAME.md`` and assembled into
``bench-out/benchmarks.md``. Tables whose header has a wall-time column and an error column
are also drawn as one speed-against-error figure beside it (``benchmarks.png``).

The project's dated record of measurements is ``docs/benchmarks/NAME.md``: sections first
written by this script and then annotated by hand (what was measured when, what was tried
and not kept). ``docs/benchmarks.md`` is not a second copy of them but their index, generated
by ``--index`` (``make bench-index``; a test keeps it in step). A run never overwrites a
section file that this script did not write (its first line, :data:`MARK`), so a run
pointed at ``docs/`` cannot lose those notes; ``--force`` overrides.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import importlib
import os
import platform
import re
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODULES = ("dem", "lifters", "fit_tf", "synth", "compare", "pipeline", "formats", "io", "infer")
#: first line of every section file this script writes (files without it are not overwritten)
MARK = "<!-- written by benchmarks.run_all; hand-edited copies lack this line -->"


def _machine() -> str:
    import numba
    import numpy as np
    import scipy

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (
        f"{cpu}, {os.cpu_count()} cores; Python {platform.python_version()}, numpy "
        f"{np.__version__}, scipy {scipy.__version__}, numba {numba.__version__}"
    )


def parse_tables(md: str) -> list[tuple[str, list[str], list[list[str]]]]:
    """Markdown tables in ``md`` as (title, header, rows); title = the nearest heading."""
    out = []
    title = ""
    lines = md.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        if line.startswith("#"):
            title = line.lstrip("#").strip()
        if (
            line.startswith("|")
            and i + 1 < len(lines)
            and re.match(r"^\|[\s:|-]+\|$", lines[i + 1].strip())
        ):
            header = [c.strip() for c in line.strip("|").split("|")]
            rows = []
            i += 2
            while i < len(lines) and lines[i].strip().startswith("|"):
                rows.append([c.strip() for c in lines[i].strip().strip("|").split("|")])
                i += 1
            out.append((title, header, rows))
            continue
        i += 1
    return out


def _number(cell: str) -> float | None:
    m = re.search(r"[-+]?\d*\.?\d+(?:[eE][-+]?\d+)?", cell.replace(",", ""))
    return float(m.group()) if m else None


def speed_error_points(md: str) -> dict[str, list[tuple[float, float]]]:
    """(wall time, error) pairs of every table that has both kinds of column."""
    series: dict[str, list[tuple[float, float]]] = {}
    for title, header, rows in parse_tables(md):
        low = [h.lower() for h in header]
        wt = next((j for j, h in enumerate(low) if "wall" in h or h.startswith("time")), None)
        er = next((j for j, h in enumerate(low) if "error" in h or "err" in h.split()), None)
        if wt is None or er is None:
            continue
        pts = []
        for r in rows:
            if len(r) <= max(wt, er):
                continue
            t, e = _number(r[wt]), _number(r[er])
            if t is not None and e is not None and t > 0 and e > 0:
                pts.append((t, e))
        if pts:
            series[f"{title} ({header[er]})"[:60]] = pts
    return series


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller cases")
    ap.add_argument("--only", action="append", choices=MODULES, help="run only these")
    ap.add_argument(
        "--out",
        default=str(ROOT / "bench-out" / "benchmarks.md"),
        help="the report; its sections go to benchmarks/ beside it (default: %(default)s)",
    )
    ap.add_argument(
        "--assemble-only",
        action="store_true",
        help="run nothing: rebuild the report from the section files beside it "
        "(docs/benchmarks.md from docs/benchmarks/ with --out docs/benchmarks.md)",
    )
    ap.add_argument(
        "--index",
        metavar="PATH",
        help="run nothing: write the index page PATH (docs/benchmarks.md) of the section "
        "files in benchmarks/ beside it",
    )
    ap.add_argument(
        "--force",
        action="store_true",
        help="overwrite section files that this script did not write (hand-edited ones)",
    )
    args = ap.parse_args(argv)
    out = Path(args.out)
    if args.index:
        index = Path(args.index)
        _write_atomic(index, index_text(index.parent / "benchmarks"))
        print(f"wrote {index}")
        return 0
    if args.assemble_only:
        assemble(out)
        return 0
    parts = out.parent / "benchmarks"  # one file per section: --only reruns just those
    names = args.only or list(MODULES)
    kept = [] if args.force else hand_edited(parts, names)
    if kept:
        print(
            f"error: {', '.join(str(k) for k in kept)} not written by this script (no first "
            "line " + repr(MARK) + "): a hand-annotated record, not overwritten. Write "
            "elsewhere with --out DIR/benchmarks.md (the default is bench-out/), or pass "
            "--force to replace them.",
            file=sys.stderr,
        )
        return 2
    parts.mkdir(parents=True, exist_ok=True)
    for name in names:
        now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        try:
            mod = importlib.import_module(f"benchmarks.bench_{name}")
        except ModuleNotFoundError as exc:
            print(f"skipping {name}: {exc}", file=sys.stderr)
            continue
        t0 = time.perf_counter()
        md = mod.main(quick=args.quick)
        took = time.perf_counter() - t0
        mode = ", quick mode" if args.quick else ""
        _write_atomic(
            parts / f"{name}.md",
            f"{MARK}\n{md.rstrip()}\n\n_(section ran in {took:.1f} s, {now}, on "
            f"{_machine()}{mode})_\n",
        )
    assemble(out)
    return 0


def hand_edited(parts: Path, names) -> list[Path]:
    """The section files among ``names`` in ``parts`` that exist and lack :data:`MARK`."""
    found = []
    for name in names:
        f = parts / f"{name}.md"
        if f.exists():
            with f.open() as fh:
                if fh.readline().rstrip("\n") != MARK:
                    found.append(f)
    return found


def _write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file beside it (the project's
    :func:`millacoustic.schema.atomic_path`, which removes it if the write fails)."""
    from millacoustic.schema import atomic_path

    with atomic_path(path, force=True, suffix=path.suffix) as tmp:
        tmp.write_text(text)


def assemble(out: Path) -> None:
    """Write ``out`` (bench-out/benchmarks.md, or the record docs/benchmarks.md) from the section files beside it
    (``benchmarks/NAME.md``, in :data:`MODULES` order) and draw the speed-against-error
    figure."""
    parts = out.parent / "benchmarks"
    sections = [
        _strip_mark((parts / f"{n}.md").read_text())
        for n in MODULES
        if (parts / f"{n}.md").exists()
    ]
    body = "\n\n".join(sections)
    head = (
        "# millac benchmarks: speed against error\n\nEach section says when it was measured, "
        "and on what: machines of one kind (2 cores), whose CPU has varied (an Intel Xeon at "
        "2.0 GHz until 2026-12-16, an AMD EPYC from 2026-12-19; timings compare only within "
        f"a section). Assembled on {_machine()}. `make bench` measures every section anew on "
        "your machine into `bench-out/benchmarks.md`; one section with `python -m "
        "benchmarks.run_all --only NAME`.\n\n"
        "![speed against error](benchmarks.png)\n\n"
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    series = speed_error_points(body)
    if series:
        from millacoustic.plotting import speed_error_figure

        speed_error_figure(series, out.with_suffix(".png"))
    _write_atomic(out, head + body + "\n")
    print(f"wrote {out}")


def index_text(parts: Path) -> str:
    """The index page of the section files in ``parts`` (``docs/benchmarks/``): for each,
    its title and the titles of its subsections, linked; nothing of their content."""
    lines = [
        "# millac benchmarks: speed against error",
        "",
        "<!-- generated by `python -m benchmarks.run_all --index docs/benchmarks.md` "
        "(make bench-index) from docs/benchmarks/; edit those files, not this one -->",
        "",
        "The dated record of measurements, one file per stage in `docs/benchmarks/`: each "
        "section says when it was measured and on what (machines of 2 cores whose CPU has "
        "varied: an Intel Xeon at 2.0 GHz until 2026-12-16, an AMD EPYC from 2026-12-19; "
        "timings compare only within a section). `make bench` measures every section anew on "
        "your machine into `bench-out/benchmarks.md` (all sections in one page, with the "
        "figure); one section with `python -m benchmarks.run_all --only NAME`.",
        "",
        "![speed against error](benchmarks.png)",
        "",
    ]
    for name in MODULES:
        f = parts / f"{name}.md"
        if not f.exists():
            continue
        heads = [
            (len(m.group(1)), m.group(2).strip())
            for m in re.finditer(r"^(#{2,3}) (.+)$", _strip_mark(f.read_text()), flags=re.M)
        ]
        title = next((t for level, t in heads if level == 2), name)
        lines.append(f"- [{title}](benchmarks/{name}.md)")
        lines += [
            f"  - [{t}](benchmarks/{name}.md#{_anchor(t)})" for level, t in heads if level == 3
        ]
    return "\n".join(lines) + "\n"


def _anchor(title: str) -> str:
    """The anchor GitHub gives a markdown heading."""
    a = re.sub(r"[^\w\- ]", "", title.strip().lower())
    return a.replace(" ", "-")


def _strip_mark(text: str) -> str:
    first, _, rest = text.partition("\n")
    return rest if first == MARK else text


if __name__ == "__main__":
    raise SystemExit(main())

"""LAMMPS's fast path for the lifters, for the engine comparison of ``bench_dem``: each
lifter a row of frozen spheres turned by ``fix move rotate``, the balls' contacts with
them ordinary pair contacts (LAMMPS's neighbour lists), against the input millac writes
(each lifter bar a turning region wall, ``fix wall/gran/region``, a region test per ball
and step). Timing only: the run is a plain ``run N`` in this process, no sampling.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import replace

import numpy as np

#: density of the lifter spheres, kg/m^3: heavy, so a contact's reduced mass is the ball's
LIFTER_DENSITY = 1e9


def lifter_spheres(R: float, length: float, count: int, height: float, offset_deg: float):
    """``(centres (n, 3), diameter)``: each lifter a row along the axis of spheres of
    diameter ``height`` touching the shell, spaced half a diameter (a round bar)."""
    d = height
    nz = max(2, int(math.ceil(length / (0.5 * d))) + 1)
    z = np.linspace(0.0, length, nz)
    out = []
    for k in range(count):
        th = math.radians(offset_deg) + 2.0 * math.pi * k / count
        rho = R - 0.5 * d
        for zz in z:
            out.append((rho * math.sin(th), -rho * math.cos(th), zz))
    return np.array(out), d


def fast_path_texts(setup, cfg, data_file: str = "fast.data") -> tuple[str, str]:
    """``(input, data)`` of the scene with its lifters as rows of frozen spheres."""
    from millacoustic.engines.lammps.writer import data_text, input_text

    sc = setup.scene
    count, h, _w, _ang, off = sc.lifters
    # the region-wall input without its lifter bars, then the spheres
    bare = replace(setup, scene=replace(sc, lifters=(0, *sc.lifters[1:])))
    text = input_text(bare, cfg, data_file)
    data = data_text(bare)
    cen, d = lifter_spheres(sc.R, sc.length, count, h, off)
    n = sc.n
    lines = data.splitlines()
    lines[lines.index(f"{n} atoms")] = f"{n + len(cen)} atoms"
    lines[lines.index("1 atom types")] = "2 atom types"
    at = lines.index("Atoms # sphere") + 2
    end = at + n
    extra = [
        f"{n + i + 1} 2 {d:.12g} {LIFTER_DENSITY:.6g} {c[0]:.12g} {c[1]:.12g} {c[2]:.12g}"
        for i, c in enumerate(cen)
    ]
    lines[end:end] = extra
    period = 2.0 * math.pi / sc.omega
    text = text.replace(
        f"read_data {data_file}\n",
        f"read_data {data_file}\ngroup balls type 1\ngroup lifters type 2\n",
    )
    text = text.replace(
        "fix integrate all nve/sphere",
        "neigh_modify exclude type 2 2\nfix integrate balls nve/sphere\n"
        f"fix turn lifters move rotate 0 0 0 0 0 1 {period:.12g}",
    )
    text = text.replace("mass(all)", "mass(balls)").replace("xcm(all,x)", "xcm(balls,x)")
    for wall in ("shell", "ends"):
        text = text.replace(
            f"fix {wall} all wall/gran/region", f"fix {wall} balls wall/gran/region"
        )
    text = text.replace("fix grav all gravity", "fix grav balls gravity")
    return text, "\n".join(lines) + "\n"


def cpu_per_run(input_text: str, data: dict[str, str], steps: int, folder) -> float:
    """CPU seconds of ``run steps`` of the input (after a 10-step warm-up run), in this
    process."""
    from millacoustic.engines.lammps.runner import open_lammps

    for name, text in data.items():
        (folder / name).write_text(text)
    (folder / "in.lmp").write_text(input_text)
    lmp = open_lammps()
    try:
        cwd = os.getcwd()
        os.chdir(folder)
        try:
            lmp.file("in.lmp")
            lmp.command("run 10")
            c0 = time.process_time()
            lmp.command(f"run {steps}")
            return time.process_time() - c0
        finally:
            os.chdir(cwd)
    finally:
        lmp.close()

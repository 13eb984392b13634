"""Every option of every command has the default of the library function it calls.

The click options read their defaults from the library (``millacoustic.defaults``, the
configuration's declarations); this checks all of them, so that a default written again in
a command, or changed in a function alone, fails here. A new option must either reach a
parameter of the same name of its command's function, be routed in ``ROUTES`` or be
listed, with its reason, in ``CLI_ONLY``.
"""

from __future__ import annotations

import importlib
import inspect
import os
from pathlib import Path

import click
import pytest

from millacoustic.cli import main

#: the library function each command calls
DELEGATES = {
    "simulate": "millacoustic.dem.stage:simulate",
    "fit-tf": "millacoustic.tf.stage:fit_tf",
    "synth": "millacoustic.synthesis.stage:synth",
    "compare": "millacoustic.analysis.stage:compare",
    "library": "millacoustic.inverse.library:build_library",
    "infer": "millacoustic.inverse.infer:infer",
    "report": "millacoustic.report:write_report",
    "export-vtk": "millacoustic.formats.vtk:export_vtk",
    "import": "millacoustic.formats.convert:import_file",
    "series": "millacoustic.series:run_series",
    "example-data": "millacoustic.lab.experiment:make_example_data",
    "init-config": "millacoustic.initconfig:write_example",
    "calibrate": "millacoustic.inverse.calibrate:calibrate",
}
#: options that reach another function or another parameter name:
#: (command, option) -> "module:function[:parameter]"
ROUTES = {
    ("simulate", "overrides"): "millacoustic.config:load_config",
    ("simulate", "mpi"): "millacoustic.engines.lammps.reader:simulate_lammps",
    ("library", "filling"): "millacoustic.inverse.library:build_library:fillings",
    ("library", "speed_fraction"): "millacoustic.inverse.library:build_library:speed_fractions",
    ("report", "timings_file"): "millacoustic.report:write_report:timings",
    ("import", "phi"): "millacoustic.formats.convert:import_file:phi_map",
}
#: compare's per-input options --a-NAME and --b-NAME are the fields of InputOptions
PER_INPUT = {"compare": ("millacoustic.analysis.inputs:InputOptions", ("a_", "b_"))}
#: options with no library counterpart, and why ("*": every command)
CLI_ONLY = {
    ("*", "progress"): "unset: a bar when stderr is a terminal, which only the CLI can tell",
    ("simulate", "engine"): "chooses the function: millac's time loop or LAMMPS",
    ("init-config", "list_"): "lists the examples instead of writing one",
}
#: defaults the Python API sets apart from the library's on purpose, and why
API_OWN = {
    ("simulate", "progress"): "no progress bar in a notebook",
    ("compare", "figures"): "figures are drawn on demand (plot_comparison)",
}


def _function(spec: str):
    module, name, *param = spec.split(":")
    return getattr(importlib.import_module(module), name), (param[0] if param else None)


def _empty(v) -> bool:
    return v is None or (isinstance(v, (tuple, list)) and len(v) == 0)


def _same(a, b) -> bool:
    """Equal, or both 'nothing' (an unrepeated option gives (), the function takes None);
    paths as paths (a path argument's default is a Path, the function's may be a str)."""
    if isinstance(a, os.PathLike) or isinstance(b, os.PathLike):
        return (
            isinstance(a, (str, os.PathLike))
            and isinstance(b, (str, os.PathLike))
            and (Path(a) == Path(b))
        )
    return (
        (_empty(a) and _empty(b))
        or (type(a) is type(b) or {type(a), type(b)} <= {int, float})
        and a == b
    )


def _cli_defaults(name: str, cmd: click.Command) -> dict:
    """The values the command's function gets when no option is given."""
    with cmd.make_context(name, [], resilient_parsing=True) as ctx:
        return dict(ctx.params)


def _target(name: str, p: click.Parameter):
    """(function, parameter name) that option ``p`` of command ``name`` reaches."""
    if (name, p.name) in ROUTES:
        fn, param = _function(ROUTES[name, p.name])
        return fn, param or p.name
    if name in PER_INPUT:
        spec, prefixes = PER_INPUT[name]
        for pre in prefixes:
            if p.name.startswith(pre):
                return _function(spec)[0], p.name[len(pre) :]
    return _function(DELEGATES[name])[0], p.name


def mismatches(group: click.Group = main) -> list[str]:
    """Every option whose default is not its library function's, as one line each."""
    out = []
    assert set(group.commands) == set(DELEGATES), "a command without its entry in DELEGATES"
    for name, cmd in sorted(group.commands.items()):
        given = _cli_defaults(name, cmd)
        for p in cmd.params:
            if not p.expose_value or p.required or (name, p.name) in CLI_ONLY:
                continue
            if ("*", p.name) in CLI_ONLY:
                continue
            fn, param = _target(name, p)
            lib = inspect.signature(fn).parameters.get(param)
            where = f"millac {name} {p.opts[0]}"
            if lib is None:
                out.append(f"{where}: {fn.__qualname__} has no parameter {param!r}")
            elif lib.default is inspect.Parameter.empty:
                out.append(f"{where}: {fn.__qualname__}({param}) has no default")
            elif not _same(given[p.name], lib.default):
                out.append(
                    f"{where} = {given[p.name]!r}, {fn.__qualname__}({param}={lib.default!r})"
                )
    return out


def test_every_cli_default_is_the_library_functions_default():
    assert mismatches() == []


def test_the_check_sees_a_disagreeing_default(monkeypatch):
    seeds = next(p for p in main.commands["library"].params if p.name == "seeds")
    monkeypatch.setattr(seeds, "default", seeds.default + 1)
    assert mismatches() == ["millac library --seeds = 3, build_library(seeds=2)"]
    threads = next(p for p in main.commands["simulate"].params if p.name == "threads")
    monkeypatch.setattr(threads, "default", 1)
    assert "millac simulate --threads = 1, simulate(threads=0)" in mismatches()


def test_an_option_the_function_lacks_is_reported(monkeypatch):
    cmd = main.commands["export-vtk"]
    monkeypatch.setattr(cmd, "params", [*cmd.params, click.Option(["--stride"], default=2)])
    assert mismatches() == ["millac export-vtk --stride: export_vtk has no parameter 'stride'"]


@pytest.mark.parametrize("name", ["simulate", "fit_tf", "synth", "compare"])
def test_the_api_keeps_the_library_defaults(name):
    """``millacoustic.api``'s stages pass their options through; where one names an option
    itself, its default is the library's (or set apart in API_OWN, with the reason)."""
    import millacoustic.api as api

    fn = getattr(api, name)
    lib, _ = _function(DELEGATES[name.replace("_", "-")])
    lib_params = inspect.signature(lib).parameters
    assert any(p.kind is p.VAR_KEYWORD for p in inspect.signature(fn).parameters.values())
    for pname, p in inspect.signature(fn).parameters.items():
        if p.default is p.empty or pname in ("output",) or (name, pname) in API_OWN:
            continue
        if name == "simulate" and pname == "set":
            other = inspect.signature(_function("millacoustic.config:load_config")[0])
            assert _same(p.default, other.parameters["overrides"].default)
            continue
        assert pname in lib_params, f"api.{name}({pname}): not a parameter of {lib.__qualname__}"
        assert _same(p.default, lib_params[pname].default), f"api.{name}({pname}={p.default!r})"

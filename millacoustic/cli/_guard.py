"""Checks every command makes on its parsed paths before it runs.

:class:`GuardedCommand` (the class of every ``millac`` subcommand) refuses an output
that is one of the command's inputs (``synth sim.h5 bank.h5 -o sim.h5``, ``--wav
sim.h5``, ``fit-tf --plot hammer.h5``, ``simulate cfg.yaml -o cfg.yaml``) before the
command does anything: :func:`millacoustic.schema.refuse_output_onto_input`.
"""

from __future__ import annotations

import click

#: parameters that name what a command writes; every other path parameter is read
#: (``sims``: the library's cache folder, both read and written, is neither)
OUTPUT_PARAMS = ("output", "wav", "plot", "outdir", "folder", "path")
NEITHER = ("sims",)


def _label(p: click.Parameter) -> str:
    if isinstance(p, click.Option):
        return "/".join(p.opts)
    return (p.name or "").upper()


class GuardedCommand(click.Command):
    """A click command that refuses outputs onto its inputs before it runs."""

    def invoke(self, ctx: click.Context):
        from ..schema import refuse_output_onto_input

        outputs, inputs = {}, {}
        for p in self.params:
            if not isinstance(p.type, click.Path) or p.name in NEITHER:
                continue
            v = ctx.params.get(p.name)
            vals = v if isinstance(v, (tuple, list)) else (v,)
            side = outputs if p.name in OUTPUT_PARAMS else inputs
            for k, x in enumerate(vals):
                if x is not None:
                    side[_label(p) + (f" #{k + 1}" if len(vals) > 1 else "")] = x
        refuse_output_onto_input(outputs, inputs)
        return super().invoke(ctx)

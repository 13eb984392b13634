"""The discrete-element model of the mill charge.

Modules: :mod:`.geometry` (shell, lifter and end-wall gaps), :mod:`.contact` (the one
linear spring-dashpot + Cundall-Strack law), :mod:`.cells` (neighbour lists),
:mod:`.step` (the time-step kernel), :mod:`.placement` (initial positions),
:mod:`.timestep` (auto dt and the stability check), :mod:`.scene` (config -> arrays),
:mod:`.engine` (the Python driver) and :mod:`.recorder` (chunked HDF5 output).
"""

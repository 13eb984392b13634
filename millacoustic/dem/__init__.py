"""The discrete-element model of the mill charge.

Modules: :mod:`.geometry` (shell, lifter and end-wall gaps), :mod:`.contact` (the contact
models behind one :func:`~.contact.model_force`: linear spring-dashpot or Hertz-Mindlin
normal force, a Cundall-Strack tangential spring in :mod:`.contact_tangential`, rolling
resistance in :mod:`.rolling`), :mod:`.cells` (neighbour lists), :mod:`.step` (the
time-step kernel: one body of passes per index range in :mod:`.step_pairs`,
:mod:`.step_walls` and :mod:`.step_records`, called serially or on threads by
:mod:`.step_par`), :mod:`.placement` (initial positions), :mod:`.timestep` (auto dt and
the stability check), :mod:`.scene` (config -> arrays), :mod:`.engine` (the Python driver,
millac's DEM engine; other engines are in :mod:`millacoustic.engines`), :mod:`.orders`
(*circumferential* orders of the shell load, not mill orders), :mod:`.recorder` (chunked
HDF5 output) and :mod:`.stage` (``millac simulate``: config -> sim.h5).
"""

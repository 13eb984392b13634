"""Other DEM engines behind ``millac simulate --engine``: each writes the same sim.h5 as
millac's own time loop (:mod:`millacoustic.dem.stage`), so that every later stage works
unchanged."""

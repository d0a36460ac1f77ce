"""Read the outputs of the sph code: snapshots, run directories, summaries (see README.md).

    import sphio
    s = sphio.load("output/sod_3d/snapshot_0001.h5")
    s.x, s.rho, s.time            # positions [N, dim], density [N] in code units, header time
    s.cgs("Density")              # in cgs, with the dataset's own conversion factor
    run = sphio.Run("output/sod_3d")
"""
from .kernels import KERNELS, interpolate_map, kernel
from .run import Run, entropy_change, snapshots, summary
from .snapshot import ALIASES, Snapshot, load
from .units import Units, unit_string

__version__ = "0.1.0"  # the sph executable's version (checked by tests/regression/sphio_package.sh)

__all__ = ["ALIASES", "KERNELS", "Run", "Snapshot", "Units", "entropy_change", "interpolate_map", "kernel",
           "load", "snapshots", "summary", "unit_string", "__version__"]

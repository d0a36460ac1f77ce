"""Write an initial-condition file in the GADGET/SWIFT layout that `sph -scene file -ic FILE` reads:
/Header (BoxSize, Dimension, NumPart_*) and /PartType0 (Coordinates, Velocities, Masses,
InternalEnergy, SmoothingLength, ParticleIDs)."""
import h5py
import numpy as np


def write_ic(path, coordinates, masses, internal_energy, smoothing_length, box, dim, velocities=None):
    """coordinates [N, 3]; masses, internal_energy, smoothing_length [N]; box: the three side lengths.
    Velocities default to rest; particle IDs are 0..N-1 in the given order."""
    x = np.asarray(coordinates, dtype=float)
    n = x.shape[0]
    with h5py.File(path, "w") as f:
        hd = f.create_group("Header")
        hd.attrs["BoxSize"] = np.asarray(box, dtype=float)
        hd.attrs["Dimension"] = dim
        hd.attrs["NumPart_ThisFile"] = np.array([n, 0, 0, 0, 0, 0], dtype=np.uint32)
        hd.attrs["NumPart_Total"] = np.array([n, 0, 0, 0, 0, 0], dtype=np.uint32)
        hd.attrs["NumPart_Total_HighWord"] = np.zeros(6, dtype=np.uint32)
        hd.attrs["MassTable"] = np.zeros(6)
        hd.attrs["Time"] = 0.0
        hd.attrs["NumFilesPerSnapshot"] = 1
        hd.attrs["Flag_Entropy_ICs"] = 0
        pt = f.create_group("PartType0")
        pt.create_dataset("Coordinates", data=x)
        pt.create_dataset("Velocities", data=np.zeros((n, 3)) if velocities is None else velocities)
        pt.create_dataset("Masses", data=masses)
        pt.create_dataset("InternalEnergy", data=internal_energy)
        pt.create_dataset("SmoothingLength", data=smoothing_length)
        pt.create_dataset("ParticleIDs", data=np.arange(n, dtype=np.int64))
    return n

"""One snapshot: header, parameters and lazily read particle datasets with their units."""
import h5py
import numpy as np

from . import units as _units

ALIASES = {
    "x": "Coordinates", "v": "Velocities", "m": "Masses", "u": "InternalEnergy", "rho": "Density",
    "P": "Pressure", "h": "SmoothingLength", "H": "KernelSupportRadius", "ids": "ParticleIDs",
    "c": "SoundSpeed", "a": "Accelerations",
}
PART = "PartType0"


def _text(v):
    return v.decode() if isinstance(v, bytes) else str(v)


class Snapshot:
    """A snapshot file. s["Density"] or s.rho reads the dataset on first use (then keeps it) in code
    units, vectors trimmed to the run's dimension; s.cgs(name) and s.quantity(name) give it in cgs."""

    def __init__(self, path):
        self.path = path
        self._cache = {}
        with h5py.File(path, "r") as f:
            hdr = f["Header"].attrs
            self.time = float(np.asarray(hdr["Time"]).reshape(-1)[0])
            self.dim = int(hdr["Dimension"])
            self.box = np.array(hdr["BoxSize"], dtype=float).reshape(-1)[: self.dim]
            self.origin = (np.array(hdr["BoxOrigin"], dtype=float)[: self.dim] if "BoxOrigin" in hdr
                           else np.zeros(self.dim))
            self.scene = _text(hdr["Scene"]) if "Scene" in hdr else ""
            self.n = int(hdr["NumPart_Total"][0]) + (int(hdr["NumPart_Total_HighWord"][0]) << 32)
            self.parameters = ({k: _text(v) for k, v in f["Parameters"].attrs.items()}
                               if "Parameters" in f else {})
            self.scheme = ({k: _text(v) for k, v in f["HydroScheme"].attrs.items()}
                           if "HydroScheme" in f else {})
            self.units = _units.Units(dict(f["Units"].attrs) if "Units" in f else None)
            self.names = sorted(f[PART].keys())
            self._attrs = {n: dict(f[PART][n].attrs) for n in self.names}

    def _name(self, name):
        full = ALIASES.get(name, name)
        if full not in self._attrs:
            raise KeyError("%s: no dataset %s (has %s)" % (self.path, full, ", ".join(self.names)))
        return full

    def __getitem__(self, name):
        full = self._name(name)
        if full not in self._cache:
            with h5py.File(self.path, "r") as f:
                data = f[PART][full][...]
            if data.ndim == 2 and data.shape[1] == 3:
                data = data[:, : self.dim]
            self._cache[full] = data
        return self._cache[full]

    def __getattr__(self, name):
        if name in ALIASES and ALIASES[name] in self.__dict__.get("_attrs", {}):
            return self[name]
        raise AttributeError(name)

    def __contains__(self, name):
        return ALIASES.get(name, name) in self._attrs

    @property
    def fields(self):
        """Every dataset by its file name (reads them all)."""
        return {n: self[n] for n in self.names}

    def exponents(self, name):
        """{cgs symbol: power} of a dataset, e.g. Density: {"g": 1, "cm": -3}."""
        return {s: p for s, p in _units.exponents(self._attrs[self._name(name)]).items() if p != 0}

    def factor(self, name):
        """The dataset's conversion factor to cgs as the file states it (1 if it states none)."""
        attrs = self._attrs[self._name(name)]
        return _units._scalar(attrs[_units.FACTOR]) if _units.FACTOR in attrs else 1.0

    def description(self, name):
        return _text(self._attrs[self._name(name)].get("Description", ""))

    def cgs(self, name):
        """The dataset in cgs."""
        return self[name] * self.factor(name)

    def quantity(self, name):
        """The dataset as a unyt array in cgs (needs unyt: Debian's python3-unyt)."""
        try:
            import unyt
        except ImportError as e:
            raise ImportError("sphio.Snapshot.quantity needs unyt (Debian: python3-unyt)") from e
        return unyt.unyt_array(self.cgs(name), _units.unit_string(self.exponents(name)))

    def __repr__(self):
        return "Snapshot(%r, t=%g, %d-D, %d particles)" % (self.path, self.time, self.dim, self.n)


def load(path):
    """The snapshot at path."""
    return Snapshot(path)

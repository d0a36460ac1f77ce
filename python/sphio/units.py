"""Units as the snapshots state them (SWIFT's convention): the /Units group gives cm, g, s, K and A per
code unit; every dataset gives its exponents of those five and its conversion factor to cgs."""
import numpy as np

# (exponent attribute, /Units attribute, cgs symbol) of the five base units.
BASE = (
    ("U_M exponent", "Unit mass in cgs (U_M)", "g"),
    ("U_L exponent", "Unit length in cgs (U_L)", "cm"),
    ("U_t exponent", "Unit time in cgs (U_t)", "s"),
    ("U_T exponent", "Unit temperature in cgs (U_T)", "K"),
    ("U_I exponent", "Unit current in cgs (U_I)", "A"),
)
FACTOR = "Conversion factor to CGS (not including cosmological corrections)"


def _scalar(v):
    """An attribute written as a one-element array (SWIFT) or as a scalar (older sph snapshots)."""
    return float(np.asarray(v).reshape(-1)[0])


class Units:
    """cm, g, s, K and A per code unit, from a snapshot's /Units group (1 where a file has none)."""

    def __init__(self, attrs=None):
        attrs = attrs or {}
        self.cgs = {sym: (_scalar(attrs[name]) if name in attrs else 1.0) for _, name, sym in BASE}

    length = property(lambda self: self.cgs["cm"])
    mass = property(lambda self: self.cgs["g"])
    time = property(lambda self: self.cgs["s"])
    velocity = property(lambda self: self.cgs["cm"] / self.cgs["s"])
    density = property(lambda self: self.cgs["g"] / self.cgs["cm"] ** 3)
    energy_per_mass = property(lambda self: self.velocity ** 2)

    def factor(self, exponents):
        """The cgs value of one code unit of a quantity with these exponents {symbol: power}."""
        return float(np.prod([self.cgs[s] ** p for s, p in exponents.items()]))

    def __repr__(self):
        return "Units(%s)" % ", ".join("%s=%g" % (s, v) for s, v in self.cgs.items())


def exponents(attrs):
    """{cgs symbol: power} of a dataset from its U_* exponent attributes ({} if it has none)."""
    return {sym: _scalar(attrs[exp]) for exp, _, sym in BASE if exp in attrs}


def unit_string(exps):
    """A unyt/astropy-style unit expression ("g*cm**-3") for exponents {symbol: power}; "dimensionless"
    when every power is 0."""
    parts = []
    for _, _, sym in BASE:
        p = exps.get(sym, 0.0)
        if p == 0:
            continue
        q = int(p) if float(p).is_integer() else p
        parts.append(sym if q == 1 else "%s**%s" % (sym, q))
    return "*".join(parts) if parts else "dimensionless"

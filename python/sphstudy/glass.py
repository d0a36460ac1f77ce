"""Glass tiles as a study axis: an option value "glass:dim=3,n=16,kernel=m4,eta=1.2348" (for
-scene_glass) names a tile by its scripts/make_glass settings; the runner makes it (or takes it from
make_glass's own cache) and passes its path. The run's cache key holds the name, not the path, so a
study's cache does not depend on where the tiles are kept. The relaxation is the initial condition's
one-off cost and is not counted in the run's cost."""
import os
import subprocess

PREFIX = "glass:"


class GlassError(Exception):
    """A glass name that cannot be made: the message names it."""


def settings(name):
    """make_glass's arguments from a glass name."""
    args = []
    for item in name[len(PREFIX):].split(","):
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise GlassError("%s: each setting is key=value (e.g. glass:dim=3,n=16,kernel=m4,eta=1.2348)" % name)
        args += ["--" + key.strip().replace("_", "-"), value.strip()]
    return args


def make(name, sph, root, ranks):
    """The path of the tile a glass name describes (made by scripts/make_glass if not cached)."""
    cmd = ["/usr/bin/python3", os.path.join(root, "scripts", "make_glass"), "--sph", sph,
           "--ranks", str(ranks)] + settings(name)
    p = subprocess.run(cmd, capture_output=True, text=True)
    lines = p.stdout.strip().splitlines()
    if p.returncode != 0 or not lines or not os.path.exists(lines[-1]):
        why = (p.stderr.strip().splitlines() or lines or ["no output"])[-1]
        raise GlassError("%s: make_glass failed: %s" % (name, why))
    return lines[-1]


def resolve(args, sph, root, ranks, lock):
    """args with every glass name replaced by its tile's path (one tile made at a time)."""
    out = []
    for a in args:
        if a.startswith(PREFIX):
            with lock:
                a = make(a, sph, root, ranks)
        out.append(a)
    return out

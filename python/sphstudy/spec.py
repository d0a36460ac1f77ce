"""A study file: its base options, axes, designs, realisations, metrics and cost, expanded into runs.

A study file is YAML (Debian's python3-yaml):

    name: sod3d                         # the study's directory under --out
    order: 1                            # --all runs the studies in this order (optional)
    title: Sod shock tube, 3-D
    base: options/sod3d.opts            # relative to the checkout
    options: {output_interval: 1e9}     # extra options on top of the base (optional)
    dim: 3                              # for the fitted order p: error ~ N^(-p/dim)
    axes:                               # any -option, a list of values; the first is the base value
      scene_resolution: [16, 32, 64]
      kernel:                           # a named axis whose values set several options
        m4: {sph_kernel: m4, sph_eta: 1.2348}
        c4: {sph_kernel: wendland_c4, sph_eta: 1.6}
    resolution: scene_resolution        # the axis the fits run over (default scene_resolution)
    designs:                            # optional: named subsets, each a factorial over the axes it
      kernels: [scene_resolution, kernel]   # names (all values, or those listed); the others keep
      integrators: {scene_resolution: [16, 32], integrator: all}   # their base value
    realisations: {count: 3, seed: scene_seed, options: {scene_jitter: 0.01}}   # optional
    metrics: {L1_density: errors.L1_density}   # name: expression over summary.json (see metrics.py)
    error: L1_density                   # the metric the front and fits use (default: the first)
    cost: cpu_seconds                   # cpu_seconds, core_seconds, rhs_evaluations, particle_updates
    targets: [0.04, 0.02, 0.01]         # target errors of the dominance table (optional)
    reference: {scene_resolution: 256}  # optional: a run on top of the base whose summary the
                                        # metrics read as ref.PATH, e.g. abs(errors.M / ref.errors.M - 1)
    quick: {axes: {scene_resolution: [16, 24]}, realisations: {count: 1}}   # what --quick replaces

The expansion is deterministic: designs in file order, each the factorial in axis order, duplicates
(a configuration two designs share) kept once at their first place.
"""
import hashlib
import itertools
import json
import os

import yaml

COSTS = ("cpu_seconds", "core_seconds", "rhs_evaluations", "particle_updates")


class StudyError(Exception):
    """A study file that cannot be run: the message names the file and the entry."""


def _fmt(value):
    """An option value as the command line spells it."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


class Axis:
    """One knob: labels in file order, each mapping to the options it sets."""

    def __init__(self, name, values, where):
        self.name = name
        self.labels, self.options = [], {}
        if isinstance(values, dict):
            items = list(values.items())
        elif isinstance(values, list) and values:
            items = [(v.pop("label") if isinstance(v, dict) and "label" in v else
                      ",".join(_fmt(x) for x in v.values()) if isinstance(v, dict) else _fmt(v), v)
                     for v in values]
        else:
            raise StudyError("%s: axis %s needs a non-empty list or mapping of values" % (where, name))
        for label, v in items:
            label = _fmt(label)
            if label in self.options:
                raise StudyError("%s: axis %s lists %s twice" % (where, name, label))
            self.labels.append(label)
            self.options[label] = ({str(k): _fmt(x) for k, x in v.items()} if isinstance(v, dict)
                                   else {name: _fmt(v)})

    @property
    def base(self):
        return self.labels[0]


class Run:
    """One run of the study: the axis labels it takes, its realisation, its complete option set."""

    def __init__(self, point, realisation, options):
        self.point = point            # {axis: label}, every axis
        self.realisation = realisation  # 0 without realisations, else 1..count
        self.options = options        # [(option, value)] in a fixed order, base file first

    def args(self):
        out = []
        for k, v in self.options:
            out += ["-" + k, v]
        return out

    def key(self, binary_id):
        """The cache key: the complete option set (base file's content included) and the binary."""
        blob = json.dumps({"options": self.options, "binary": binary_id}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


class Study:
    def __init__(self, path, root, quick=False):
        self.path, self.root = path, root
        try:
            with open(path) as f:
                raw = yaml.safe_load(f)
        except (OSError, yaml.YAMLError) as e:
            raise StudyError("%s: cannot read the study file: %s" % (path, str(e).splitlines()[0]))
        if not isinstance(raw, dict):
            raise StudyError("%s: a study file is a YAML mapping" % path)
        self.quick = bool(quick and "quick" in raw)
        if self.quick:
            raw = self._apply_quick(raw, raw["quick"])
        self.raw = raw
        where = os.path.basename(path)
        self.name = str(raw.get("name", os.path.splitext(where)[0]))
        self.title = str(raw.get("title", self.name))
        self.about = str(raw.get("about", "")).strip()
        self.dim = int(raw.get("dim", 1))
        self.base_file = raw.get("base")
        self.extra = {str(k): _fmt(v) for k, v in (raw.get("options") or {}).items()}
        self.axes = [Axis(str(k), v, where) for k, v in (raw.get("axes") or {}).items()]
        if not self.axes:
            raise StudyError("%s: no axes" % where)
        names = [a.name for a in self.axes]
        self.resolution = str(raw.get("resolution", "scene_resolution"))
        if self.resolution not in names:
            self.resolution = None  # no resolution axis: no fits
        self.designs = self._designs(raw.get("designs"), where)
        self.realisations = self._realisations(raw.get("realisations"), where)
        self.metrics = {str(k): str(v) for k, v in (raw.get("metrics") or {}).items()}
        if not self.metrics:
            raise StudyError("%s: no metrics" % where)
        self.error = str(raw.get("error", next(iter(self.metrics))))
        if self.error not in self.metrics:
            raise StudyError("%s: error %s is not one of the metrics" % (where, self.error))
        self.cost = str(raw.get("cost", "cpu_seconds"))
        if self.cost not in COSTS:
            raise StudyError("%s: cost %s is not one of %s" % (where, self.cost, ", ".join(COSTS)))
        self.targets = [float(t) for t in raw.get("targets", [])]
        ref = raw.get("reference")
        if ref is not None and not isinstance(ref, dict):
            raise StudyError("%s: reference must map options to values" % where)
        self.reference = {str(k): _fmt(v) for k, v in ref.items()} if ref else None
        self.publish = bool(raw.get("publish", True))  # --all runs it and puts it in docs/tradeoffs.md
        # Designs that only run when named (--design), not in --all's map (e.g. the glass arrangements,
        # whose tiles cost a relaxation first).
        self.unpublished = [str(d) for d in (raw.get("unpublished") or [])]
        unknown = [d for d in self.unpublished if d not in self.designs]
        if unknown and self.quick:  # --quick's own designs
            self.unpublished = [d for d in self.unpublished if d in self.designs]
        elif unknown:
            raise StudyError("%s: unpublished names unknown designs %s" % (where, ", ".join(unknown)))
        self.order = float(raw.get("order", 1e9))  # --all's order (so a budget cuts the last)
        self.base_options = self._base_options(where)

    @staticmethod
    def _apply_quick(raw, quick):
        out = dict(raw)
        for k, v in quick.items():
            if k in ("axes", "realisations") and isinstance(v, dict) and isinstance(raw.get(k), dict):
                out[k] = dict(raw[k], **v)
            else:
                out[k] = v
        return out

    def _designs(self, designs, where):
        """{design: {axis: [labels]}}: a list names axes varied over all their values, a mapping gives
        each named axis its labels (a list, or `all`); unnamed axes keep their base value."""
        if designs is None:
            return {"all": {a.name: list(a.labels) for a in self.axes}}
        if not isinstance(designs, dict) or not designs:
            raise StudyError("%s: designs must map a name to a list of axes or to {axis: [values]}" % where)
        names = [a.name for a in self.axes]
        out = {}
        for d, spec in designs.items():
            spec = {str(a): "all" for a in spec} if isinstance(spec, list) else dict(spec or {})
            bad = [a for a in spec if a not in names]
            if bad:
                raise StudyError("%s: design %s names unknown axes %s" % (where, d, ", ".join(bad)))
            sel = {}
            for a, labels in spec.items():
                axis = self.axis(a)
                labels = list(axis.labels) if labels in ("all", None) else [_fmt(x) for x in labels]
                unknown = [x for x in labels if x not in axis.options]
                if unknown and self.quick:  # --quick cut the axis: keep what is left, or its first value
                    labels = [x for x in labels if x in axis.options] or [axis.labels[0]]
                elif unknown:
                    raise StudyError("%s: design %s: axis %s has no value %s" % (where, d, a, ", ".join(unknown)))
                sel[a] = labels
            out[str(d)] = sel
        return out

    @staticmethod
    def _realisations(r, where):
        if not r:
            return None
        count = int(r.get("count", 1))
        if count < 1:
            raise StudyError("%s: realisations.count must be >= 1" % where)
        if count == 1 and not r.get("options"):
            return None
        return {"count": count, "seed": str(r.get("seed", "scene_seed")),
                "options": {str(k): _fmt(v) for k, v in (r.get("options") or {}).items()}}

    def _base_options(self, where):
        """The base file's options as (name, value) pairs, so that the key sees the file's content."""
        if not self.base_file:
            return []
        path = os.path.join(self.root, self.base_file)
        try:
            with open(path) as f:
                text = f.read()
        except OSError:
            raise StudyError("%s: base options file %s not found" % (where, path))
        out = []
        for line in text.splitlines():
            line = line.split("#", 1)[0].split()
            if not line:
                continue
            if not line[0].startswith("-"):
                raise StudyError("%s: %s: cannot read the line %r" % (where, path, " ".join(line)))
            out.append((line[0][1:], " ".join(line[1:]) if len(line) > 1 else "true"))
        return out

    def axis(self, name):
        return next(a for a in self.axes if a.name == name)

    def points(self, design=None):
        """The distinct axis points of the study (or of one design), in a fixed order."""
        if design is not None and design not in self.designs:
            raise StudyError("%s: no design %s (designs: %s)" % (self.path, design, ", ".join(self.designs)))
        seen, out = set(), []
        for name, varied in self.designs.items():
            if design is not None and name != design:
                continue
            lists = [varied.get(a.name, [a.base]) for a in self.axes]
            for combo in itertools.product(*lists):
                if combo not in seen:
                    seen.add(combo)
                    out.append(dict(zip([a.name for a in self.axes], combo)))
        return out

    def options_of(self, point, realisation=0):
        opts = dict(self.base_options)
        opts.update(self.extra)
        for a in self.axes:
            opts.update(a.options[point[a.name]])
        if self.realisations and realisation:
            opts.update(self.realisations["options"])
            opts[self.realisations["seed"]] = str(realisation)
        return list(opts.items())  # base file's order, then the extra options, then the axes

    def runs(self, design=None):
        count = self.realisations["count"] if self.realisations else 0
        out = []
        for p in self.points(design):
            for r in (range(1, count + 1) if count else [0]):
                out.append(Run(p, r, self.options_of(p, r)))
        return out

    def reference_run(self):
        """The reference run (base settings with the reference's options on top), or None: metrics read
        its summary.json as `ref.` (e.g. a high-resolution run the error is measured against)."""
        if not self.reference:
            return None
        base = {a.name: a.base for a in self.axes}
        opts = dict(self.options_of(base))
        opts.update(self.reference)
        run = Run(dict(base), 0, list(opts.items()))
        run.label = "reference (%s)" % ", ".join("%s %s" % kv for kv in self.reference.items())
        return run

    def differs(self, point):
        """The axis labels of a point that differ from the base, resolution left out: its label."""
        d = [(a.name, point[a.name]) for a in self.axes
             if a.name != self.resolution and point[a.name] != a.base]
        return ", ".join("%s %s" % kv for kv in d) if d else "base"

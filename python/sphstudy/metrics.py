"""Metric expressions over a run's summary.json.

A metric is an arithmetic expression whose names are dotted paths into summary.json, e.g.
`errors.L1_density`, `abs(errors.nu_eff)`, `abs(errors.mode_amplitude / 0.0123 - 1)` or
`1 / errors.survival_orbits`; allowed are numbers, + - * / **, unary minus, and the functions
abs, min, max, log, log10, sqrt. Nothing else is evaluated (no attribute access beyond the path, no
calls of other names), so a study file cannot run code.
"""
import ast
import math

FUNCTIONS = {"abs": abs, "min": min, "max": max, "log": math.log, "log10": math.log10, "sqrt": math.sqrt}
BINARY = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
          ast.Div: lambda a, b: a / b, ast.Pow: lambda a, b: a ** b}


class MetricError(Exception):
    pass


def _path(node):
    """The dotted path of a Name/Attribute chain, or None."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
        return ".".join(reversed(parts))
    return None


def lookup(summary, dotted):
    d = summary
    for k in dotted.split("."):
        if not isinstance(d, dict) or k not in d:
            raise MetricError("summary.json has no %s" % dotted)
        d = d[k]
    if isinstance(d, bool) or not isinstance(d, (int, float)):
        raise MetricError("%s in summary.json is not a number" % dotted)
    return float(d)


def _walk(node, leaf):
    """The value of an expression tree whose summary paths leaf(path) gives; with leaf returning None the
    arithmetic is skipped and the walk only checks that every node is allowed (MetricError if not)."""
    if isinstance(node, ast.Expression):
        return _walk(node.body, leaf)
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
        return float(node.value)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        v = _walk(node.operand, leaf)
        return None if v is None else (-v if isinstance(node.op, ast.USub) else v)
    if isinstance(node, ast.BinOp) and type(node.op) in BINARY:
        a, b = _walk(node.left, leaf), _walk(node.right, leaf)
        return None if a is None or b is None else BINARY[type(node.op)](a, b)
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in FUNCTIONS \
            and not node.keywords:
        args = [_walk(x, leaf) for x in node.args]
        return None if any(x is None for x in args) else float(FUNCTIONS[node.func.id](*args))
    path = _path(node)
    if path is not None:
        return leaf(path)
    raise MetricError("not allowed in a metric: %s (numbers, summary paths, + - * / ** and %s only)"
                      % (ast.dump(node)[:60], ", ".join(FUNCTIONS)))


def check(expr):
    """Parses expr once so that a bad study file fails before any run."""
    try:
        tree = ast.parse(expr, mode="eval")
    except SyntaxError as e:
        raise MetricError("cannot parse the metric %r: %s" % (expr, e.msg))
    try:
        _walk(tree, lambda path: None)
    except MetricError as e:
        raise MetricError("the metric %r: %s" % (expr, e))
    return tree


def evaluate(expr, summary):
    """The metric's value for one run; MetricError if a path is missing or the arithmetic fails."""
    try:
        return _walk(check(expr), lambda path: lookup(summary, path))
    except (ZeroDivisionError, ValueError, OverflowError) as e:
        raise MetricError("metric %r: %s" % (expr, e))

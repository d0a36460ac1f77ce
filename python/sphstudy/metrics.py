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


def _eval(node, summary):
    if isinstance(node, ast.Expression):
        return _eval(node.body, summary)
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
        return float(node.value)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        v = _eval(node.operand, summary)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.BinOp) and type(node.op) in BINARY:
        return BINARY[type(node.op)](_eval(node.left, summary), _eval(node.right, summary))
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in FUNCTIONS \
            and not node.keywords:
        return float(FUNCTIONS[node.func.id](*[_eval(a, summary) for a in node.args]))
    path = _path(node)
    if path is not None:
        return lookup(summary, path)
    raise MetricError("not allowed in a metric: %s" % ast.dump(node)[:60])


def check(expr):
    """Parses expr once so that a bad study file fails before any run."""
    try:
        tree = ast.parse(expr, mode="eval")
    except SyntaxError as e:
        raise MetricError("cannot parse the metric %r: %s" % (expr, e.msg))
    _check(tree.body, expr)
    return tree


def _check(node, expr):
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
        return
    if _path(node) is not None:
        return
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        return _check(node.operand, expr)
    if isinstance(node, ast.BinOp) and type(node.op) in BINARY:
        _check(node.left, expr)
        return _check(node.right, expr)
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in FUNCTIONS \
            and not node.keywords:
        for a in node.args:
            _check(a, expr)
        return
    raise MetricError("the metric %r uses something other than numbers, summary paths, + - * / ** "
                      "and %s" % (expr, ", ".join(FUNCTIONS)))


def evaluate(expr, summary):
    """The metric's value for one run; MetricError if a path is missing or the arithmetic fails."""
    try:
        return _eval(check(expr), summary)
    except (ZeroDivisionError, ValueError, OverflowError) as e:
        raise MetricError("metric %r: %s" % (expr, e))

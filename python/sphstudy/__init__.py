"""The speed-accuracy study engine behind scripts/study: study files (spec), cached runs (runner),
metric expressions (metrics), fronts and fits (analysis), runs.csv/report.md (report), figures (plots),
and the published map docs/tradeoffs.md (tradeoffs)."""
__version__ = "0.1.0"

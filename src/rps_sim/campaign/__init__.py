"""``rps-sim campaign``: many lockstep scenarios from one SPEC file, on a Dask cluster.

The pure cores: ``spec`` (the SPEC file, validated), ``expr`` (the tied keys' arithmetic),
``scenarios`` (spec -> the scenario list with their seeds, deterministic), ``table`` (rows,
Parquet parts and the results table), ``plot`` (figures from the table). ``engine`` is the one
seam where a chunk of scenarios is simulated; ``run`` is the shell (cluster, progress, files).
docs/campaigns.md describes the SPEC format and the outputs.
"""

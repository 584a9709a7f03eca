"""The metrics stage (SPEC §6): what a job's image scores against its reference, computed in the
worker before the store. It imports only `bssrdf_api`; the store and the report read its columns.

`metrics.job.job_metrics` composes the pieces: `bias` (the bias test, interval, minimum detectable
bias), `variance_verdict` (finite / infinite / unknown), `uniformity`, `flip`, `timing`, `sidak`.
"""

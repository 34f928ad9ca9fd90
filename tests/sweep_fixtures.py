"""The sweep tests' shared set-up: a small rollout study (12 runs), a study from TOML text, the
rows of a result table without the columns that differ from run to run, and a LocalCluster on
127.0.0.1 (closed by whoever opens it: ``with cluster(...) as c``)."""

from __future__ import annotations

import tomllib

from gcs.sweep_study import parse_study

ROLLOUTS = '''name = "small-robustness"
kind = "rollout"
scenario = "thesis"
seed = 11
draws = 6
[run]
start_jitter_km = 1.0
fault_jitter_s = 5.0
[[axis]]
key = "kappa"
values = [0.4, 0.6]
[[axis]]
key = "vehicle[1].base[0]"
uniform = [-1.0, 1.0]
relative = true
'''
TIMING = {"elapsed_s"}  # columns that differ from run to run whatever the inputs


def study(text: str = ROLLOUTS):
    return parse_study(tomllib.loads(text), source="test")


def rows_of(table) -> list[dict]:
    """The table's rows, without the TIMING columns."""
    return [{k: v for k, v in r.items() if k not in TIMING} for r in table.to_pylist()]


def cluster(**kw):
    from dask.distributed import LocalCluster

    return LocalCluster(processes=True, host="127.0.0.1", dashboard_address=None, **kw)

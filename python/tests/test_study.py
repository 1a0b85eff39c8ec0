"""`sledctl.study.sweep` against `sledctl sweep --json`, case by case:
in-process and on a Dask LocalCluster of two workers."""

import pytest

import sledctl.study as study

# 2 pulses x 2 seats x 2 slacks x 5 settings = 40 cases.
KW = dict(pulses="fig17:1..2", seats=["A", "B"], slack=["0in", "2in"], load_limiters="15g,20g,25g,30g,35g", zero_damping=True, t_end="0.2 s")
FLAGS = ["--pulses", "fig17:1..2", "--seat", "A,B", "--slack", "0in,2in", "--load-limiter", "15g,20g,25g,30g,35g", "--zero-damping", "--t-end", "0.2 s"]


@pytest.fixture(scope="module")
def cli_cases(cli_json):
    doc = cli_json("sweep", *FLAGS, "--json")
    assert doc["cases_run"] == 40 and doc["cases_failed"] == 0
    return doc["cases"]


def test_in_process_equals_the_cli(cli_cases):
    s = study.sweep(**KW)
    assert len(s.cases) == 40
    assert s.cases == cli_cases
    assert study.plan_size(**KW) == 40


def test_a_local_cluster_of_two_workers_equals_the_cli(cli_cases):
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, Client(cluster) as client:
        s = study.sweep(**KW, client=client, batch_size=7)
    assert s.batches == 6
    for got, want in zip(s.cases, cli_cases):
        assert got == want, want["label"]
    assert len(s.cases) == len(cli_cases)


def test_vary_and_a_study_group_plan_as_the_cli(cli_json):
    doc = cli_json("sweep", "--vary", "RB=6000lbf:10000lbf:3", "--load-limiter", "25g", "--t-end", "0.1s", "--json")
    s = study.sweep(vary=("RB", "6000lbf", "10000lbf", 3), load_limiters=["25g"], t_end="0.1s", threads=1)
    assert s.cases == doc["cases"]
    assert study.plan_size(study="fig43") == 25


@pytest.mark.parametrize(
    "kwargs,named",
    [
        (dict(load_limiters="15 furlongs"), "--load-limiter"),
        (dict(pulses="fig17:5..1"), "--pulses"),
        (dict(vary="RB=1:2"), "--vary"),
        (dict(study="fig7"), "--study"),
        (dict(seats=["A", 3.5]), "3.5"),
        (dict(batch_size=0, client="local"), "batch_size"),
    ],
)
def test_bad_input_raises_value_error_naming_the_argument(kwargs, named):
    with pytest.raises(ValueError, match=named):
        study.sweep(**kwargs)

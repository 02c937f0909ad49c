"""Root conftest: load the bench pytest plugin when its pytest11 entry point is not
installed yet (an editable install made before the plugin existed)."""
from importlib.metadata import entry_points

if not any(ep.value == "io_clients.bench.pytest_plugin" for ep in entry_points(group="pytest11")):
    pytest_plugins = ["io_clients.bench.pytest_plugin"]


import subprocess  # noqa: E402
import sys  # noqa: E402

import pytest  # noqa: E402

_CLUSTER_CHILD = """
import sys, dask
from distributed import LocalCluster
from io_clients.sweep.sweep import _LOCAL_CONFIG
if __name__ == "__main__":
    with dask.config.set(_LOCAL_CONFIG):
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                          silence_logs=50) as cluster:
            print(cluster.scheduler_address, flush=True)
            sys.stdin.read()  # until the test session closes our stdin
"""


@pytest.fixture(scope="session")
def dask_scheduler(tmp_path_factory):
    """The address of a local Dask cluster (2 worker processes) hosted by a child process of its
    own: a cluster whose workers are children of the long test session's process never came up
    after some of the other tests had run there (their nanny never restarted or started them)."""
    script = tmp_path_factory.mktemp("dask") / "cluster.py"
    script.write_text(_CLUSTER_CHILD)
    proc = subprocess.Popen([sys.executable, str(script)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    address = proc.stdout.readline().strip()
    if not address:
        proc.kill()
        pytest.fail("the local Dask cluster did not start")
    yield address
    proc.stdin.close()
    try:
        proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()

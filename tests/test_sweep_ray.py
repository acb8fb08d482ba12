"""`trot sweep --ray`: cells as Ray tasks give the results the local pool gives; a Ray that
is missing or an address that does not answer is one line."""

import sys
from pathlib import Path

import pytest

from trotcli.check import SharedStop
from trotcli.runner import StopFlag
from trotcli.sweep.cells import build
from trotcli.sweep.executor import ExecutorError
from trotcli.sweep.local import LocalExecutor
from trotcli.sweep.ray_cluster import RayExecutor
from trotcli.sweep.spec import load_sweep
from trotcli.sweep.store import Store

SMOKE = Path(__file__).resolve().parents[1] / "sweeps" / "missions" / "smoke-forward.yaml"


def _jobs(tmp_path, sub):
    p = tmp_path / "s.yaml"
    p.write_text(f"missions: [{SMOKE}]\naxes:\n  friction: [0.5, 1.0]\n")
    store = Store(tmp_path / sub)
    store.create()
    return [c.job(str(store.log_path(c.id))) for c in build(load_sweep(p))]


def test_ray_tasks_give_the_pool_results(tmp_path):
    ray = pytest.importorskip("ray", reason="Ray is not installed (pip install -e '.[ray]')")
    local = LocalExecutor(1, SharedStop())
    by_pool = {r["id"]: r for r in local.results(_jobs(tmp_path, "pool"))}
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        ex = RayExecutor(None, StopFlag())  # the Ray this process started: not shut by it
        by_ray = {r["id"]: r for r in ex.results(_jobs(tmp_path, "ray"))}
        ex.close()
        assert ray.is_initialized()
    finally:
        ray.shutdown()
    assert by_ray.keys() == by_pool.keys() and len(by_ray) == 2
    for cid, r in by_ray.items():
        assert r["status"] == "done", r
        assert r["metrics"] == by_pool[cid]["metrics"]  # each cell carries its own seed


def test_address_that_does_not_answer_is_one_line(tmp_path):
    pytest.importorskip("ray", reason="Ray is not installed (pip install -e '.[ray]')")
    with pytest.raises(ExecutorError, match=r"--ray 127.0.0.1:9: no Ray cluster answers there"):
        RayExecutor("127.0.0.1:9", StopFlag())
    with pytest.raises(ExecutorError, match="give HOST:PORT"):
        RayExecutor("nohost", StopFlag())


def test_ray_not_installed_is_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    with pytest.raises(ExecutorError, match=r"Ray is not installed \(pip install -e '.\[ray\]'\)"):
        RayExecutor("auto", StopFlag())

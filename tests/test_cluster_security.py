"""A cluster that lets no one in (issue 24): a plain-TCP scheduler on another machine is
refused in one line; on loopback a TLS scheduler and its workers run a sweep equal to the
local engine's, and a client without the certificate is refused; a script that would start
a LocalCluster without the ``__main__`` guard is named in one line."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import brake_mol as bm
from brake_mol.parallel.main_guard import guarded
from brake_mol.parallel.security import check_address, is_loopback

EX3 = bm.Scene.paper_example(3).replace(friction="regularised")


@pytest.mark.parametrize(
    "address, local",
    [
        ("tcp://127.0.0.1:8786", True),
        ("tcp://localhost:8786", True),
        ("tcp://[::1]:8786", True),
        ("inproc://10.0.0.5/123/1", True),
        ("tcp://10.1.2.3:8786", False),
        ("tcp://192.168.0.7:8786", False),
        ("10.1.2.3:8786", False),
    ],
)
def test_loopback_addresses(address, local):
    assert is_loopback(address) is local


def test_plain_tcp_to_another_machine_is_refused_before_connecting():
    pytest.importorskip("distributed")
    with pytest.raises(bm.SceneError) as info:
        bm.sweep(EX3, "p_star", [100.0], engine="dask", scheduler="tcp://10.1.2.3:8786")
    msg = str(info.value)
    assert "\n" not in msg and "runs the code any client sends" in msg and "ssh -N -L" in msg
    with pytest.raises(bm.SceneError, match="needs certificates"):
        check_address("tls://10.1.2.3:8786", None)
    check_address("tls://10.1.2.3:8786", object())  # with certificates: allowed
    check_address("tcp://127.0.0.1:8786", None)


def test_a_scheduler_file_of_another_machine_is_refused(tmp_path):
    pytest.importorskip("distributed")
    f = tmp_path / "sched.json"
    f.write_text('{"address": "tcp://10.1.2.3:8786", "type": "Scheduler"}')
    with pytest.raises(bm.SceneError, match=r"scheduler file .*plain tcp:// to another"):
        bm.sweep(EX3, "p_star", [100.0], engine="dask", scheduler=str(f))


def test_a_tls_cluster_runs_the_sweep_and_refuses_a_client_without_certificates(tmp_path):
    distributed = pytest.importorskip("distributed")
    pytest.importorskip("cryptography")
    from brake_mol.parallel.security import cluster_security, make_certificates

    paths = make_certificates(tmp_path / "certs")
    assert (paths["key"].stat().st_mode & 0o077) == 0  # the key is its owner's only
    sec = cluster_security(tmp_path / "certs")
    import logging

    with distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=False,
        host="127.0.0.1",
        protocol="tls://",
        security=sec,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tls://127.0.0.1")
        values = [150.0, 300.0, 450.0]
        tls = bm.sweep(
            EX3, "p_star", values, engine="dask", scheduler=address, security=sec, progress=False
        )
        local = bm.sweep(EX3, "p_star", values, progress=False)
        np.testing.assert_array_equal(tls.stop_times, local.stop_times)
        # a client without the cluster's certificate: plain TCP to the TLS port, or TLS
        # with a certificate of another CA: the handshake fails, no task runs
        with pytest.raises((OSError, TimeoutError)):
            distributed.Client(address.replace("tls://", "tcp://"), timeout=3)
        make_certificates(tmp_path / "other")
        with pytest.raises((OSError, TimeoutError)):
            distributed.Client(address, timeout=3, security=cluster_security(tmp_path / "other"))
        with pytest.raises(bm.SceneError, match="needs certificates"):
            bm.sweep(EX3, "p_star", values, engine="dask", scheduler=address, progress=False)


SCRIPT = """
import brake_mol as bm
scene = bm.Scene.paper_example(3).replace(friction="regularised")
{body}
"""


@pytest.mark.parametrize(
    "body, ok",
    [
        ('bm.sweep(scene, "p_star", [100.0], engine="dask", workers=1)', False),
        (
            'if __name__ == "__main__":\n'
            '    r = bm.sweep(scene, "p_star", [100.0], engine="dask", workers=1, progress=False)\n'
            '    print("T*", r.stop_times[0])',
            True,
        ),
    ],
)
def test_a_script_without_the_main_guard_is_named_in_one_line(tmp_path, body, ok):
    pytest.importorskip("distributed")
    script = tmp_path / "job.py"
    script.write_text(textwrap.dedent(SCRIPT.format(body=body)))
    run = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=180, cwd=tmp_path
    )
    if ok:
        assert run.returncode == 0 and "T*" in run.stdout, run.stderr[-2000:]
    else:
        assert run.returncode != 0
        last = run.stderr.strip().splitlines()[-1]
        assert "job.py line 4 starts worker processes outside" in last, run.stderr[-1500:]
        assert 'if __name__ == "__main__"' in last
        assert "Nanny failed" not in run.stderr and run.stderr.count("\n") < 30


def test_guarded_reads_the_script():
    src = textwrap.dedent(
        """
        import x
        x.run()
        def f():
            x.run()
        if __name__ == "__main__":
            x.run()
        if "__main__" == __name__:
            f()
        """
    )
    assert not guarded(src, 3)
    assert guarded(src, 5) and guarded(src, 7) and guarded(src, 9)

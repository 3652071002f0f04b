"""``safemimic collect --ray-address``: a dead or malformed address is a one-line error, not minutes of
Ray's retries, and no file is made."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from safemimic.cli.collect import ray_address_error
from safemimic.cli.main import main


def _closed_port() -> int:
    with socket.socket() as s:  # bound then closed: nothing listens there afterwards
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_a_dead_ray_address_is_refused_before_anything_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "d.h5"
    address = f"127.0.0.1:{_closed_port()}"
    assert main(["collect", "--out", str(out), "--pairs", "1", "--ray-address", address]) == 2
    err = capsys.readouterr().err
    assert err.startswith("safemimic collect: --ray-address") and "nothing answers there" in err
    assert "ray start --head" in err
    assert not out.exists()


@pytest.mark.parametrize("address", ["nohost", "host:port", ":6379", "ray://", "host:\u00b2", "[]:6379"])
def test_a_malformed_ray_address_is_named(address: str) -> None:
    assert "is not HOST:PORT" in (ray_address_error(address) or "")


def test_a_port_out_of_range_and_an_unknown_host_are_named() -> None:
    assert "not in 1-65535" in (ray_address_error("127.0.0.1:70000") or "")
    assert "not in 1-65535" in (ray_address_error("127.0.0.1:0") or "")
    assert "cannot resolve host" in (ray_address_error("no-such-host.invalid:6379", timeout=2.0) or "")


def test_a_listening_address_and_auto_pass() -> None:
    assert ray_address_error("auto") is None
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert ray_address_error(f"127.0.0.1:{port}") is None
        assert ray_address_error(f"ray://127.0.0.1:{port}") is None


def test_an_ipv6_address_in_brackets_passes() -> None:
    if not socket.has_ipv6:
        pytest.skip("no IPv6 on this machine")
    with socket.socket(socket.AF_INET6) as s:
        try:
            s.bind(("::1", 0))
        except OSError:
            pytest.skip("no IPv6 loopback on this machine")
        s.listen()
        port = s.getsockname()[1]
        assert ray_address_error(f"[::1]:{port}") is None


def test_ray_address_with_task_scenes_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["collect", "--out", str(tmp_path / "t.h5"), "--task-scenes", "--ray-address", "auto"]
    assert main(argv) == 2
    assert "not --task-scenes" in capsys.readouterr().err

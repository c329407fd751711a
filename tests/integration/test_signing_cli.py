"""The command line's side of signing and binding: --signing-key, and the 0.0.0.0 warning."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from harness import write_mission

import companion.flight
from companion.cli import main
from companion.errors import LinkNotOpened


def _no_autopilot(mission: Any, url: str, out: Path, **kwargs: Any) -> Any:
    _no_autopilot.mission = mission  # type: ignore[attr-defined]
    raise LinkNotOpened(f"no autopilot on {url} (nothing flew)")


@pytest.fixture
def nothing_flies(monkeypatch: pytest.MonkeyPatch) -> Any:
    monkeypatch.setattr(companion.flight, "fly", _no_autopilot)
    return _no_autopilot


def test_listening_on_every_interface_unsigned_is_warned_of(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], nothing_flies: Any
) -> None:
    path = write_mission(tmp_path)
    argv = ["fly", str(path), "--connect", "udpin:0.0.0.0:14540", "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "warning: --connect udpin:0.0.0.0:14540 listens on every interface" in err
    assert "--signing-key" in err


def test_a_signed_link_or_one_interface_is_not_warned_of(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], nothing_flies: Any
) -> None:
    path = write_mission(tmp_path)
    key = tmp_path / "isoline.key"
    key.write_bytes(bytes(range(32)))
    out = str(tmp_path / "o")
    assert main(["fly", str(path), "--connect", "udpin:127.0.0.1:14540", "--out", out]) == 2
    signed = ["--connect", "udpin:0.0.0.0:14540", "--out", out, "--signing-key", str(key)]
    assert main(["fly", str(path), *signed]) == 2
    assert "warning" not in capsys.readouterr().err
    signing = nothing_flies.mission.link.signing
    assert signing.required and signing.key() == bytes(range(32))


def test_a_signing_key_that_will_not_read_is_refused_before_anything_flies(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], nothing_flies: Any
) -> None:
    path = write_mission(tmp_path)
    argv = ["fly", str(path), "--connect", "udpin:127.0.0.1:14540", "--out", str(tmp_path / "o")]
    assert main([*argv, "--signing-key", str(tmp_path / "missing.key")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --signing-key ") and "missing.key: cannot read" in err


def test_the_missions_key_file_is_checked_when_it_is_loaded(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "empty.key").write_text("\n")
    path = write_mission(tmp_path, {"link": {"signing": {"key_file": "empty.key"}}})
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "mission.yaml: link.signing.key_file: " in err and "the file is empty" in err


def test_an_autopilot_that_does_not_sign_is_named_as_the_likely_cause(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Over loopback UDP, a fake PX4 without a key: every frame is dropped as unsigned."""
    from companion.flight import fake_autopilot

    path = write_mission(tmp_path)
    key = tmp_path / "isoline.key"
    key.write_text("only the companion has this\n")
    out = tmp_path / "o"
    with fake_autopilot(path, flavour="px4", speedup=50, log=tmp_path / "fake.log") as port:
        argv = ["fly", str(path), "--connect", f"udpout:127.0.0.1:{port}", "--out", str(out)]
        assert main([*argv, "--speedup", "50", "--signing-key", str(key)]) == 2
    err = capsys.readouterr().err
    assert "signing dropped" in err and "unsigned" in err
    assert "does the autopilot sign, with this key?" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "no_link" and summary["link"]["frames_dropped"]["unsigned"] > 0

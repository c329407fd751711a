"""The mission file's ``link`` section: MAVLink 2 signing, and the signing key's file.

A signing key is 32 bytes. A key file holds either exactly those 32 bytes
(binary), or a passphrase (UTF-8 text, surrounding whitespace and the final
newline stripped) that is hashed with SHA-256 into the key, as MAVProxy's
``signing setup PASSPHRASE`` and QGroundControl's signing key field do, so
the same passphrase gives the same key in all three.

``key_file`` is relative to the mission file. The key itself is never put in
the mission file: the flight record copies the mission, and a key in it
would be in every ``flight.jsonl``.

>>> import hashlib
>>> passphrase_key("correct horse") == hashlib.sha256(b"correct horse").digest()
True
>>> LinkConfig().signing is None
True
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from pydantic import ValidationInfo, field_validator

from companion.config.base import Frozen, mission_relative

__all__ = ["KEY_LEN", "LinkConfig", "SigningConfig", "passphrase_key", "read_signing_key"]

KEY_LEN = 32  # [bytes], MAVLink 2's secret key


def passphrase_key(passphrase: str) -> bytes:
    """The 32-byte key of a passphrase: its SHA-256 (MAVProxy's and QGroundControl's rule)."""
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def read_signing_key(path: str | Path) -> bytes:
    """The signing key in the file at `path`: its 32 bytes, or its passphrase's SHA-256.

    Raises
    ------
    ValueError
        The file cannot be read, or holds neither 32 bytes nor a passphrase
        (empty, or binary that is not 32 bytes long); the message names the file.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the signing key: {exc.strerror or exc}") from exc
    if len(data) == KEY_LEN:
        return data
    try:
        passphrase = data.decode("utf-8").strip()
    except UnicodeDecodeError:
        raise ValueError(
            f"{path}: not a signing key: {len(data)} bytes of binary (a key file holds "
            f"exactly {KEY_LEN} bytes, or a passphrase as text)"
        ) from None
    if not passphrase:
        raise ValueError(f"{path}: not a signing key: the file is empty")
    return passphrase_key(passphrase)


class SigningConfig(Frozen):
    """MAVLink 2 signing on the autopilot's link (``link.signing``).

    Attributes
    ----------
    key_file
        The key's file, relative to the mission file (see the module docstring).
    required
        Drop (and count) every frame that is unsigned, wrongly signed or
        replayed. ``false``: sign what we send, check what is signed, and
        still take unsigned frames (a link being moved over to signing).
    timestamp_file
        Where the last signing timestamp sent is kept across restarts,
        relative to the mission file; default: the key file's name with
        ``.timestamp`` added. An onboard computer without a real-time clock
        boots with an old time, and a frame signed behind what the autopilot
        last took from us is a replay to it: the companion never signs below
        the timestamp kept there (`companion.mavlink.signing_store`).
    setup
        Send the key to the autopilot with SETUP_SIGNING once it is found,
        disarmed, before anything else (ArduPilot takes it on any link and
        signs at once; PX4 takes it on USB only). Until the autopilot's first
        signed frame, its unsigned frames are taken; then signing is as
        ``required`` says. For the bench, on a link no one else can hear:
        the key crosses it in the clear.
    """

    key_file: Path
    required: bool = True
    timestamp_file: Path | None = None
    setup: bool = False

    @field_validator("key_file")
    @classmethod
    def _readable(cls, value: Path, info: ValidationInfo) -> Path:
        path = mission_relative(value, info)
        read_signing_key(path)  # a key that will not read is refused before anything flies
        return path

    @field_validator("timestamp_file")
    @classmethod
    def _relative(cls, value: Path | None, info: ValidationInfo) -> Path | None:
        return None if value is None else mission_relative(value, info)

    def key(self) -> bytes:
        """The 32-byte secret key."""
        return read_signing_key(self.key_file)

    @property
    def timestamp_path(self) -> Path:
        """The file the last signing timestamp is kept in (see `timestamp_file`)."""
        if self.timestamp_file is not None:
            return self.timestamp_file
        return self.key_file.with_name(self.key_file.name + ".timestamp")


class LinkConfig(Frozen):
    """The ``link`` section: how the companion trusts what comes over MAVLink."""

    signing: SigningConfig | None = None  # None: no signing (a warning when listening widely)

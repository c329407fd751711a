"""The mission's link signing: its key, the timestamp kept across restarts, SETUP_SIGNING.

`open_link` is the link every flight opens: the transport the URL names,
signed as the mission's ``link.signing`` says, starting from the timestamp
kept on disk (`companion.mavlink.signing_store`) and keeping it as it goes.

`setup_signing` is ``link.signing.setup``: once the autopilot is found, the
companion sends it the key with SETUP_SIGNING (the key and the timestamp to
start from), then waits for the autopilot's first validly signed frame. Until
then its unsigned frames are taken (it has no key yet); from then on signing
is as ``required`` says. ArduPilot takes SETUP_SIGNING on any link while
disarmed and signs at once; PX4 takes it only on USB, so over UDP the wait
ends with an error naming that (docs/mavlink.md, "Signing").
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from companion.config import MissionFile
from companion.errors import SigningNotSetUp
from companion.mavlink.autopilot import AutopilotInfo
from companion.mavlink.clock import Clock
from companion.mavlink.connection import MavLink
from companion.mavlink.signing import LinkSigning
from companion.mavlink.signing_store import TimestampStore

__all__ = ["SETUP_WAIT_S", "link_signing", "open_link", "setup_signing"]

logger = logging.getLogger(__name__)

SETUP_WAIT_S = 10.0
"""How long the autopilot has to sign after SETUP_SIGNING [s, the autopilot's clock]."""


def link_signing(
    mission: MissionFile, *, wall: Callable[[], float] | None = None
) -> tuple[LinkSigning, TimestampStore] | None:
    """The signing of the mission's link and its timestamp's store; None without ``link.signing``.

    The signing starts from the later of the wall clock (`wall`, None: the
    system's) and the timestamp kept. With ``setup``, unsigned frames are taken until the
    autopilot signs (`setup_signing`).
    """
    cfg = mission.link.signing
    if cfg is None:
        return None
    store = TimestampStore(cfg.timestamp_path, wall=wall)
    signing = LinkSigning(
        cfg.key(), timestamp=store.initial(), required=cfg.required and not cfg.setup
    )
    return signing, store


def open_link(
    mission: MissionFile, url: str, *, clock: Clock, wall: Callable[[], float] | None = None
) -> MavLink:
    """The mission's link at `url` (not yet open), signed as the mission says."""
    signed = link_signing(mission, wall=wall)
    if signed is None:
        return MavLink.from_url(url, clock=clock)
    signing, store = signed
    return MavLink.from_url(url, clock=clock, signing=signing, signing_store=store)


async def setup_signing(link: MavLink, autopilot: AutopilotInfo, *, required: bool) -> None:
    """Send the link's key to `autopilot` (SETUP_SIGNING) and wait until it signs.

    Raises
    ------
    SigningNotSetUp
        The autopilot sent no validly signed frame within `SETUP_WAIT_S`
        (PX4 over anything but USB; an armed ArduPilot refuses it).
    """
    signing = link.codec.signing
    if signing is None:
        raise ValueError("setup_signing needs a signed link")
    msg = link.codec.mav.setup_signing_encode(
        autopilot.system_id, autopilot.component_id, signing.key, signing.state.timestamp
    )
    signed_before = signing.accepted_signed
    with link.subscribe(system_id=autopilot.system_id, component_id=autopilot.component_id) as sub:
        link.send(msg)
        try:
            async with link.clock.timeout(SETUP_WAIT_S):
                while True:
                    got = await sub.get()
                    if got.get_signed() and signing.accepted_signed > signed_before:
                        break
        except TimeoutError:
            raise SigningNotSetUp(
                f"SETUP_SIGNING: {autopilot.autopilot.name} sent no signed frame within "
                f"{SETUP_WAIT_S:g} s (PX4 takes the key on USB only; ArduPilot only disarmed)"
            ) from None
    signing.required = required
    logger.info(
        "%s: signing set up on %d/%d; unsigned frames %s from now on",
        link.transport.description,
        autopilot.system_id,
        autopilot.component_id,
        "dropped" if required else "taken",
    )

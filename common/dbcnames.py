"""A DBC's message and signal names to their indices, and the sentence a user reads when a name
is not there. The ECU's codec (``ecu.com.codec``) and the plant's encoder
(``plant.contract.encoder``) look names up alike, at start-up only (never in a loop).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from vecu.common.errors import ConfigError


def message_index(index: Mapping[str, int], names: Sequence[str], name: str) -> int:
    """``index[name]``, or a ConfigError naming the messages the DBC has (``names``)."""
    try:
        return index[name]
    except KeyError:
        have = ", ".join(names)
        raise ConfigError(f"message {name!r} is not in the DBC; it has: {have}") from None


def signal_slot(
    slots: Mapping[tuple[str, str], int],
    signals: Sequence[tuple[str, str]],
    message: str,
    signal: str,
    where: str = "in message",
) -> int:
    """``slots[(message, signal)]``, or a ConfigError naming the signals of ``message`` among
    ``signals`` ((message, signal) pairs); ``where`` words what they are ("signal 'X' is not
    <where> M")."""
    try:
        return slots[(message, signal)]
    except KeyError:
        have = ", ".join(s for m, s in signals if m == message)
        raise ConfigError(f"signal {signal!r} is not {where} {message}; it has: {have}") from None

"""The one codec module: bytes on a key <-> typed messages, with a typed error on bad input.

JSON for control messages, msgpack for frames and audio (docs/keys.md). Encoders and decoders are
built once per type and reused.

What a service sends is held to its contract as strictly as what it receives
(``Codec.encode_checked``): a reply or sample is decoded again before it goes out, and one that
breaks its type's bounds — most often a text that quotes the user's words at length — has its
texts cut to their maximum lengths (``fit_texts``, ending in "…"); one that still does not fit
is not sent (``ContractBroken``) rather than sent for the peer to fail on.
"""

from __future__ import annotations

import functools
from typing import Any, Literal

import msgspec
import msgspec.inspect as inspect
import zenoh

from common.keys import contract, template
from common.messages import ErrorReply


class DecodeError(ValueError):
    """A payload that is not a valid message of its key's type; ``str()`` is a one-line reason."""

    def __init__(self, key: str, type_name: str, reason: str):
        self.key, self.type_name, self.reason = key, type_name, reason
        super().__init__(f"bad {type_name} on {key}: {reason}")


class Codec:
    """Encode and decode one message type in one format."""

    def __init__(self, message_type: type, fmt: Literal["json", "msgpack"], key: str = ""):
        self.type, self.format, self.key = message_type, fmt, key
        module = msgspec.json if fmt == "json" else msgspec.msgpack
        self._encoder = module.Encoder()
        self._decoder = module.Decoder(message_type)
        mime = "application/json" if fmt == "json" else "application/msgpack"
        self.encoding = zenoh.Encoding(f"{mime};{message_type.__name__}")

    def encode(self, message: Any) -> bytes:
        if not isinstance(message, self.type):
            raise TypeError(f"{self.key or 'codec'} carries {self.type.__name__}, "
                            f"not {type(message).__name__}")
        return self._encoder.encode(message)

    def encode_checked(self, message: Any) -> bytes:
        """``encode``, held to the type's bounds: decoded again before it goes out, its texts
        cut to their maximum lengths if one is too long; ContractBroken if it still breaks
        them (a list too long, a number out of range)."""
        data = self.encode(message)
        try:
            self._decoder.decode(data)
            return data
        except (msgspec.ValidationError, ValueError, TypeError, OverflowError):
            pass
        fitted = fit_texts(message)
        data = self.encode(fitted)
        try:
            self._decoder.decode(data)
        except (msgspec.ValidationError, ValueError, TypeError, OverflowError) as exc:
            raise ContractBroken(f"the {self.type.__name__} made for {self.key} breaks its own "
                                 f"contract: {_one_line(str(exc))}") from None
        return data

    def decode(self, payload: bytes | bytearray | memoryview) -> Any:
        try:
            return self._decoder.decode(payload)
        except (msgspec.DecodeError, msgspec.ValidationError) as exc:
            raise DecodeError(self.key, self.type.__name__, _one_line(str(exc))) from None
        except (ValueError, TypeError, OverflowError) as exc:  # raised by a __post_init__
            raise DecodeError(self.key, self.type.__name__, _one_line(str(exc))) from None


class ContractBroken(ValueError):
    """A message this side made that its own type refuses, even with its texts cut."""


def fit_texts(message: Any) -> Any:
    """``message`` with every text longer than its type allows cut to its maximum length (the
    last character "…"); the same object when nothing was too long."""
    return _fit(message, _type_info(type(message)))


@functools.lru_cache(maxsize=None)
def _type_info(message_type: type) -> inspect.Type:
    return inspect.type_info(message_type)


def _fit(value: Any, info: inspect.Type) -> Any:
    if isinstance(info, inspect.StrType):
        limit = info.max_length
        if isinstance(value, str) and limit is not None and len(value) > limit:
            return value[:max(0, limit - 1)] + "…" if limit > 0 else ""
        return value
    if isinstance(info, inspect.StructType):
        if not isinstance(value, info.cls):
            return value
        changed = {}
        for field in info.fields:
            item = getattr(value, field.name)
            fitted = _fit(item, field.type)
            if fitted is not item:
                changed[field.name] = fitted
        return msgspec.structs.replace(value, **changed) if changed else value
    if isinstance(info, (inspect.ListType, inspect.VarTupleType)) and \
            isinstance(value, (list, tuple)):
        items = [_fit(item, info.item_type) for item in value]
        if all(a is b for a, b in zip(items, value)):
            return value
        return items if isinstance(value, list) else tuple(items)
    if isinstance(info, inspect.DictType) and isinstance(value, dict):
        fitted = {_fit(k, info.key_type): _fit(v, info.value_type) for k, v in value.items()}
        same = all(a is b and fitted[a] is value[b] for a, b in zip(fitted, value))
        return value if same and len(fitted) == len(value) else fitted
    if isinstance(info, inspect.UnionType):
        for option in info.types:
            if isinstance(option, inspect.StructType) and isinstance(value, option.cls):
                return _fit(value, option)
            if isinstance(option, inspect.StrType) and isinstance(value, str):
                return _fit(value, option)
            if isinstance(option, (inspect.ListType, inspect.DictType)) and \
                    isinstance(value, (list, dict)):
                return _fit(value, option)
        return value
    if isinstance(info, inspect.Metadata):
        return _fit(value, info.type)
    return value


def _one_line(text: str, limit: int = 300) -> str:
    line = " ".join(text.split())
    return line if len(line) <= limit else line[: limit - 1] + "…"


def _codec(key: str, role: Literal["publish", "request", "reply"]) -> Codec:
    c = contract(key)
    message_type = getattr(c, role)
    if message_type is None:
        raise KeyError(f"{key} carries no {role} messages ({c.kind})")
    return Codec(message_type, c.encoding, key)


def publisher_options(key: str) -> dict:
    """How a publisher of ``key`` is declared: its samples' encoding, and blocking (not
    dropping) when the link is congested unless the key's samples are lossy."""
    return {"encoding": sample_codec(key).encoding,
            "congestion_control": zenoh.CongestionControl.DROP if contract(key).lossy
            else zenoh.CongestionControl.BLOCK}


def sample_codec(key: str) -> Codec:
    """The codec of the samples published on ``key``."""
    return _cached(template(key), "publish")


def request_codec(key: str) -> Codec:
    """The codec of the query payloads sent to ``key``."""
    return _cached(template(key), "request")


def reply_codec(key: str) -> Codec:
    """The codec of a queryable's successful replies on ``key``."""
    return _cached(template(key), "reply")


@functools.cache
def _cached(key: str, role: Literal["publish", "request", "reply"]) -> Codec:
    # one codec per key shape, however many sessions and workers there are
    return _codec(key, role)


ERROR_CODEC = Codec(ErrorReply, "json", "reply_err")

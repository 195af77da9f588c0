"""Whose session it is: the token a client chose for it, kept only as a hash.

A client starts a session with an utterance carrying a token of its choice
(``Utterance.token``, 256 random bits from ``secrets``). Only the dialog receives utterances
(the router's rules), so the token travels from that client to the dialog alone. The dialog
keeps the token's SHA-256 and takes an utterance for the session only with a token of the same
hash, compared in constant time. A session started without a token (a client older than tokens)
stays open to any utterance, as before; every specrepair client sends one.

Why a token and not the sender's Zenoh identity: a Sample's ``source_info`` is whatever the
publisher put there (unauthenticated), and every command line shares one Zenoh user, so neither
tells one client's session from another's.
"""

from __future__ import annotations

import hashlib
import hmac


def token_digest(token: str | None) -> str | None:
    """The SHA-256 of ``token`` in hex, or None for no token."""
    if token is None:
        return None
    return hashlib.sha256(token.encode()).hexdigest()


def may_speak(owner_digest: str | None, token: str | None) -> bool:
    """True if an utterance with ``token`` may speak in a session owned by ``owner_digest``
    (None: a session started without a token, open to anybody)."""
    if owner_digest is None:
        return True
    if token is None:
        return False
    return hmac.compare_digest(owner_digest, token_digest(token))

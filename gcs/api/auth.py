"""Bearer-token auth: mutating endpoints need ``Authorization: Bearer <token>`` (401 without,
403 with a wrong one); the WebSocket takes ``?token=``. GETs are open. With no token set
(``settings.token`` empty) nothing is checked."""

from __future__ import annotations

import secrets

from fastapi import HTTPException, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

_bearer = HTTPBearer(auto_error=False, description="the service's token (see `gcs serve`)")


def check(expected: str | None, given: str | None) -> int | None:
    """None when ``given`` is right, else the HTTP status: 401 missing, 403 wrong."""
    if not expected:
        return None
    if not given:
        return 401
    return None if secrets.compare_digest(given.encode(), expected.encode()) else 403


async def require_token(request: Request) -> None:
    creds: HTTPAuthorizationCredentials | None = await _bearer(request)
    expected = getattr(request.app.state.settings, "token", None)
    status = check(expected, creds.credentials if creds else None)
    if status == 401:
        raise HTTPException(
            401,
            "missing bearer token: send Authorization: Bearer <token>",
            headers={"WWW-Authenticate": "Bearer"},
        )
    if status == 403:
        raise HTTPException(403, "wrong token")

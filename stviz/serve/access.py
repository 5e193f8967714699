"""Who may reach the page.  It binds 127.0.0.1 unless told otherwise; any other
host needs a token (generated, or --token), given once in the URL
(?token=...) and then carried by a cookie; a request without it gets 403."""
from __future__ import annotations

import hmac
import secrets

from solver.errors import StvizError

LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")
COOKIE = "stviz_token"
MIN_TOKEN = 16                     # characters of a --token


def new_token() -> str:
    return secrets.token_urlsafe(24)


def is_local(host: str) -> bool:
    """127.0.0.1, localhost or ::1: the hosts that need no token.  Any other,
    even another loopback address, needs one."""
    return host in LOCAL_HOSTS


def check_host(host, token):
    """(host, token): a local host needs no token (one given is still required);
    any other host gets a new token unless one is given.  A bad token or host
    is a StvizError."""
    host = str(host).strip()
    if not host:
        raise StvizError("--host: empty")
    if token is not None:
        token = str(token)
        if len(token) < MIN_TOKEN or not all(c.isalnum() or c in "-_." for c in token):
            raise StvizError(f"--token must be at least {MIN_TOKEN} characters of letters, digits, "
                             f"'-', '_' or '.'")
    elif not is_local(host):
        token = new_token()
    return host, token


def token_middleware(token: str):
    """aiohttp middleware: 403 unless the request carries `token` (query or cookie);
    a request with it in the query sets the cookie, so the page's own requests
    (scripts, the websocket) pass."""
    from aiohttp import web

    want = token.encode()

    def ok(value) -> bool:
        return value is not None and hmac.compare_digest(str(value).encode(), want)

    @web.middleware
    async def check(request, handler):
        by_query = ok(request.query.get("token"))
        if not (by_query or ok(request.cookies.get(COOKIE))):
            return web.Response(status=403, text="403: this stviz server needs its token "
                                "(the URL it printed: ...?token=...)\n")
        try:
            response = await handler(request)
        except web.HTTPException as e:          # the redirect of / to index.html
            if by_query:
                e.set_cookie(COOKIE, token, httponly=True, samesite="Strict")
            raise
        if by_query and isinstance(response, web.StreamResponse) and not response.prepared:
            response.set_cookie(COOKIE, token, httponly=True, samesite="Strict")
        return response
    return check

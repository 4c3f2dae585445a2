"""gRPC channels to the project's services: the bearer token, readiness and clear errors."""

from __future__ import annotations

import os
from typing import Any, Callable, TypeVar

import grpc

TOKEN_ENV = "WINDFARM_TOKEN"
"""The environment variable holding the shared token (as for the learner and the actors)."""

TLS_CA_ENV = "WINDFARM_TLS_CA"
"""The environment variable naming the CA file (PEM) that signed the learner's TLS certificate."""

T = TypeVar("T")


class ServiceError(RuntimeError):
    """A call the service refused or could not complete.

    Attributes:
        code: the gRPC status code (e.g. ``grpc.StatusCode.INVALID_ARGUMENT``).
        details: the service's message, which names the field or environment at fault.
    """

    def __init__(self, method: str, code: grpc.StatusCode, details: str) -> None:
        super().__init__(f"{method}: {code.name}: {details}")
        self.method = method
        self.code = code
        self.details = details


class _BearerToken(
    grpc.UnaryUnaryClientInterceptor,
    grpc.UnaryStreamClientInterceptor,
    grpc.StreamUnaryClientInterceptor,
):
    """Adds ``authorization: Bearer <token>`` to every call."""

    def __init__(self, token: str) -> None:
        self._header = ("authorization", f"Bearer {token}")

    def _with_token(self, details: Any) -> Any:
        return details._replace(metadata=list(details.metadata or []) + [self._header])

    def intercept_unary_unary(self, continuation, details, request):  # type: ignore[no-untyped-def]
        return continuation(self._with_token(details), request)

    def intercept_unary_stream(self, continuation, details, request):  # type: ignore[no-untyped-def]
        return continuation(self._with_token(details), request)

    def intercept_stream_unary(self, continuation, details, request_iterator):  # type: ignore[no-untyped-def]
        return continuation(self._with_token(details), request_iterator)


def resolve_token(token: str | None) -> str:
    """The token to send: ``token`` if given, else ``$WINDFARM_TOKEN`` (empty: none)."""
    return token if token is not None else os.environ.get(TOKEN_ENV, "")


def resolve_tls_ca(tls_ca: str | None) -> str:
    """The CA file to trust: ``tls_ca`` if given, else ``$WINDFARM_TLS_CA`` (empty: plaintext)."""
    return tls_ca if tls_ca is not None else os.environ.get(TLS_CA_ENV, "")


def open_channel(
    address: str, token: str | None = None, ready_timeout_s: float = 30.0, tls_ca: str | None = None
) -> grpc.Channel:
    """A channel to ``address`` (``host:port``) sending the token, once it is connected: TLS
    trusting the CA in the PEM file ``tls_ca`` (default ``$WINDFARM_TLS_CA``), else plaintext.

    Raises:
        ConnectionError: nothing answers at ``address`` within ``ready_timeout_s`` (with TLS also:
            the learner's certificate is not signed by that CA, or does not name that host).
    """
    target = address.removeprefix("http://").removeprefix("https://")
    ca_file = resolve_tls_ca(tls_ca)
    if ca_file:
        with open(ca_file, "rb") as pem:
            credentials = grpc.ssl_channel_credentials(root_certificates=pem.read())
        plain = grpc.secure_channel(target, credentials)
    else:
        plain = grpc.insecure_channel(target)
    secret = resolve_token(token)
    channel = grpc.intercept_channel(plain, _BearerToken(secret)) if secret else plain
    try:
        grpc.channel_ready_future(channel).result(timeout=ready_timeout_s)
    except grpc.FutureTimeoutError as error:
        plain.close()
        tls = f" over TLS with the CA {ca_file}" if ca_file else " (plaintext; a TLS learner needs a CA)"
        raise ConnectionError(f"no gRPC service answers at {target}{tls} (waited {ready_timeout_s} s)") from error
    return channel


def call(method: str, function: Callable[..., T], request: Any, timeout_s: float | None = None) -> T:
    """``function(request)``, turning a gRPC failure into a :class:`ServiceError`."""
    try:
        return function(request, timeout=timeout_s)
    except grpc.RpcError as error:
        raise ServiceError(method, error.code(), error.details() or "") from None

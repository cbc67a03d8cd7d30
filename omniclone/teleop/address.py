"""UDP endpoints as the user writes them (HOST:PORT), and whether an address is loopback."""

from __future__ import annotations

import ipaddress
import socket

DEFAULT_PORT: int = 9870
LOOPBACK_HOST: str = "127.0.0.1"


def parse_endpoint(text: str, *, default_host: str = LOOPBACK_HOST, what: str = "address") -> tuple[str, int]:
    """`HOST:PORT`, `:PORT`, `[v6]:PORT` or `HOST` -> (numeric host, port); the host is resolved once here."""
    text = text.strip()
    host, port_text = text, str(DEFAULT_PORT)
    if text.startswith("["):
        end = text.find("]")
        if end < 0:
            raise ValueError(f"{what} {text!r}: missing ']' (expected [IPv6]:PORT)")
        host, rest = text[1:end], text[end + 1 :]
        if rest:
            if not rest.startswith(":"):
                raise ValueError(f"{what} {text!r}: expected [IPv6]:PORT")
            port_text = rest[1:]
    elif text.count(":") == 1:
        host, port_text = text.split(":")
    host = host or default_host
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"{what} {text!r}: port {port_text!r} is not a number (expected HOST:PORT)") from None
    if not 0 <= port <= 65535:
        raise ValueError(f"{what} {text!r}: port {port} outside 0..65535")
    return resolve_host(host, what=what), port


def resolve_host(host: str, *, what: str = "address") -> str:
    """The numeric IP address of `host`."""
    try:
        ipaddress.ip_address(host)
        return host
    except ValueError:
        pass
    try:
        info = socket.getaddrinfo(host, None, type=socket.SOCK_DGRAM)
    except socket.gaierror as exc:
        raise ValueError(f"{what} {host!r}: cannot resolve host ({exc.strerror})") from None
    return str(info[0][4][0])


def is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8 and ::1 (a packet that never leaves this machine)."""
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def family_of(host: str) -> socket.AddressFamily:
    return socket.AF_INET6 if ipaddress.ip_address(host).version == 6 else socket.AF_INET


def format_endpoint(endpoint: tuple[str, int]) -> str:
    host, port = endpoint[0], endpoint[1]
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"

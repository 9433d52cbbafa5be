"""Console script ``vplus-bridge``: ``demo`` (the main job) and, with the service, ``serve``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any


def _demo(args: argparse.Namespace) -> int:
    from vplus_bridge.demo.report import run_demo

    return run_demo(args.out, seeds=args.seeds)


def is_loopback(host: str) -> bool:
    import ipaddress

    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_bind(host: str, has_token: bool, allow_insecure: bool) -> str | None:
    """Why binding ``host`` is refused, or None."""
    if is_loopback(host) or has_token or allow_insecure:
        return None
    return (
        f"refusing to listen on {host} without an API token: set VPLUS_BRIDGE_API_TOKEN, "
        "bind to 127.0.0.1, or pass --allow-insecure-bind (VPLUS_BRIDGE_ALLOW_INSECURE_BIND=true)"
    )


def _serve(args: argparse.Namespace) -> int:
    import uvicorn

    from vplus_bridge.api.idlespin import unavailable_reason
    from vplus_bridge.app import create_app
    from vplus_bridge.settings import Settings

    overrides: dict[str, Any] = {k: v for k, v in (("host", args.host), ("port", args.port)) if v is not None}
    if args.allow_insecure_bind:
        overrides["allow_insecure_bind"] = True
    if args.busy_poll_s is not None:
        overrides["busy_poll_s"] = args.busy_poll_s
    if args.idle_spin_s is not None:
        overrides["idle_spin_s"] = args.idle_spin_s
    settings = Settings(**overrides)
    reason = check_bind(settings.host, settings.api_token is not None, settings.allow_insecure_bind)
    if reason is None and settings.idle_spin_s > 0 and "idle_spin_s" in settings.model_fields_set:
        reason = unavailable_reason()  # asked for explicitly (a default that cannot run only warns)
    if reason:
        print(f"vplus-bridge: {reason}", file=sys.stderr)
        return 2
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, log_level=args.log_level)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vplus-bridge", description="Active damping of oscillating DLOs.")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="reproduce the seed's experiment on its three strips")
    demo.add_argument("--out", default="demo-output", help="folder for the table, plots and programs")
    demo.add_argument("--seeds", type=int, default=1, help="noise seeds per case")
    demo.set_defaults(func=_demo)
    serve = sub.add_parser("serve", help="run the REST service (uvicorn)")
    serve.add_argument("--host", default=None, help="default 127.0.0.1 (VPLUS_BRIDGE_HOST)")
    serve.add_argument("--port", type=int, default=None, help="default 8000 (VPLUS_BRIDGE_PORT)")
    serve.add_argument(
        "--allow-insecure-bind", action="store_true", help="allow a non-loopback host without a token"
    )
    serve.add_argument(
        "--busy-poll-s",
        type=float,
        default=None,
        help="keep the loop awake this long after activity, one core busy (VPLUS_BRIDGE_BUSY_POLL_S; 0 = off)",
    )
    serve.add_argument(
        "--idle-spin-s",
        type=float,
        default=None,
        help="keep every CPU spinning at idle priority this long after activity "
        "(VPLUS_BRIDGE_IDLE_SPIN_S; default 1, 0 = off)",
    )
    serve.add_argument("--log-level", default="info")
    serve.set_defaults(func=_serve)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())

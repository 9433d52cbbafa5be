"""Console script ``vplus-emulator serve [--host --port --realtime]``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="vplus-emulator", description="The emulated RX130 + JR3 + V+ cell.")
    sub = parser.add_subparsers(dest="command", required=True)
    serve = sub.add_parser("serve", help="run the emulator service (uvicorn)")
    serve.add_argument("--host", default=None, help="default 127.0.0.1 (VPLUS_EMULATOR_HOST)")
    serve.add_argument("--port", type=int, default=None, help="default 8100 (VPLUS_EMULATOR_PORT)")
    serve.add_argument(
        "--realtime", type=float, default=None, help="default real-time factor of /v1/clock/advance"
    )
    serve.add_argument("--log-level", default="info")
    args = parser.parse_args(argv)
    import uvicorn

    from emulator.server.app import EmulatorSettings, create_app

    overrides = {
        k: v
        for k, v in (("host", args.host), ("port", args.port), ("realtime", args.realtime))
        if v is not None
    }
    settings = EmulatorSettings(**overrides)
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, log_level=args.log_level)
    return 0


if __name__ == "__main__":
    sys.exit(main())

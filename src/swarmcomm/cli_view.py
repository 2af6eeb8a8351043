"""``swarmcomm view``: play a trial in the browser, served locally or written as one HTML file."""

from __future__ import annotations

import argparse
import ipaddress
import sys
from collections.abc import Callable
from typing import Any

from swarmcomm.config import ConfigError

__all__ = ["add_view", "cmd_view"]

VIEW_EXAMPLES = """examples:
  swarmcomm view                                  # serve http://127.0.0.1:8765/
  swarmcomm view goal --model visual --N 200 --port 8800
  swarmcomm view targets --N-o 4 --out targets.html    # one self-contained file (offline)
"""


def _web_stack() -> None:
    try:
        import starlette  # noqa: F401
        import uvicorn  # noqa: F401
    except ImportError:
        raise ConfigError("swarmcomm view needs starlette and uvicorn: pip install "
                          "\"swarmcomm[view]\"", field="view") from None


def cmd_view(args: argparse.Namespace, overrides: dict[str, Any]) -> int:
    from swarmcomm.view.params import run_request

    params = dict(overrides)
    params.update(task=args.task, seed=args.seed)
    if args.model is not None:
        params["model"] = args.model
    if args.stride is not None:
        params["stride"] = args.stride
    req = run_request({}, base=params)  # bad values: one message, exit code 2
    if args.out is not None:  # an empty --out is refused, never taken as "serve"
        from swarmcomm.files import check_output_path
        from swarmcomm.view.page import write_html
        from swarmcomm.view.record import record_trial

        check_output_path(args.out)
        if not str(args.out).lower().endswith((".html", ".htm")):
            raise ConfigError(f"--out must name an .html file, got {args.out!r}", field="out")
        rec = record_trial(req.cfg, req.seed, stride=req.stride)
        path = write_html(rec, args.out)
        size = path.stat().st_size / 1e6
        print(f"wrote {path} ({rec.n} agents, {rec.n_frames} frames, {size:.1f} MB): open it "
              "in a browser, it needs no server or network")
        return 0
    if not 0 <= args.port <= 65535:
        raise ConfigError(f"--port must be in [0, 65535], got {args.port}", field="port")
    _web_stack()
    from swarmcomm.view.server import bind, create_app, serve

    # the page answers to its own address only (DNS rebinding): --host and --allow-host names
    app = create_app(params, hosts=[args.host, *args.allow_host])
    sock = bind(args.host, args.port)
    host, port = sock.getsockname()[:2]
    shown = f"[{host}]" if ":" in host else host
    url = f"http://{shown}:{port}/"
    if not _loopback(args.host):
        print(f"swarmcomm view: warning: listening on {args.host}: anyone who can reach it can "
              "open the page and run trials here (there is no authentication)",
              file=sys.stderr)

    def started() -> None:
        print(f"swarmcomm view: serving {url} (Ctrl-C to stop)", flush=True)
        if args.open:
            import webbrowser

            webbrowser.open(url)

    serve(app, sock, started)
    return 0


def _loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def add_view(sub, add_config_options: Callable[..., None],
             config_overrides: Callable[[argparse.Namespace], dict[str, Any]]) -> None:
    """The ``view`` subcommand; the configuration options are those of ``simulate``."""
    from swarmcomm.comm import names as model_names
    from swarmcomm.tasks import names

    p = sub.add_parser("view", allow_abbrev=False, help="play a trial in the browser (served "
                       "locally, or one self-contained HTML file)",
                       description="Play a trial in the browser: play, pause, step, a time\n"
                       "slider, each model's links, a clicked agent's N_i and occluded lines of\n"
                       "sight (docs/model.md section 3.3). Served on 127.0.0.1, the sliders (N,\n"
                       "r_r, r_o, r_a, n_top, d_vis, phi), the model and the task rerun the\n"
                       "trial; --out writes one HTML file that plays offline.",
                       epilog=VIEW_EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("task", nargs="?", default="flock", help=f"task: {', '.join(names())} "
                   "[flock]")
    p.add_argument("--model", default=None, help="communication model: "
                   f"{', '.join(model_names())} [metric]")
    p.add_argument("--seed", type=int, default=0, help="the trial's seed, in [0, 2**63)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on [127.0.0.1: "
                   "this machine only]")
    p.add_argument("--port", type=int, default=8765, help="port to listen on (0: any free "
                   "one) [8765]")
    p.add_argument("--allow-host", metavar="NAME", action="append", default=[],
                   help="a further name the server answers to in the Host header (e.g. this "
                   "machine's name with --host 0.0.0.0; repeatable) [127.0.0.1, localhost, "
                   "[::1] and --host only]")
    p.add_argument("--out", metavar="FILE.html", default=None, help="write the trial as one "
                   "self-contained HTML file (no server, works offline) instead of serving")
    p.add_argument("--stride", type=int, default=None, help="iterations between shown frames "
                   "[automatic: at most 400,000 agent-frames]")
    p.add_argument("--open", action="store_true", help="open the page in the default browser")
    add_config_options(p, skip=("model",))
    p.set_defaults(func=lambda args: cmd_view(args, config_overrides(args)))

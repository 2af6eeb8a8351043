"""The viewer's page: one HTML file with its script and style inline (no CDN, no other request).

The page is ``static/viewer.html`` with ``viewer.css`` and the scripts (``viewer_data.js``:
decoding and lines of sight; ``viewer_draw.js``: the canvas; ``viewer_ui.js``: controls and
playback) pasted in, and a boot object as JSON: in server mode the starting parameters and the
session's token (the page asks ``/api/run`` for the trial, sending the token), in a
self-contained file the trial itself (:func:`write_html`), which then plays with the network
off.
"""

from __future__ import annotations

import json
import re
from importlib import resources
from pathlib import Path
from typing import Any

from swarmcomm import __version__
from swarmcomm.comm.base import names as model_names
from swarmcomm.files import atomic_file
from swarmcomm.tasks.base import names as task_names
from swarmcomm.view.data import trial_json
from swarmcomm.view.params import RunRequest, sliders
from swarmcomm.view.record import Recording

__all__ = ["page_html", "server_boot", "file_boot", "write_html", "SCRIPTS"]

#: The page's scripts, in the order they run.
SCRIPTS = ("viewer_data.js", "viewer_draw.js", "viewer_ui.js")


def _static(name: str) -> str:
    return resources.files("swarmcomm.view").joinpath("static", name).read_text("utf-8")


def _params(req: RunRequest) -> dict[str, Any]:
    """The parameters the page shows and sends (the server adds the command line's others)."""
    cfg = req.cfg
    out: dict[str, Any] = {"task": cfg.task, "model": cfg.comm.model, "seed": req.seed,
                           "steps": cfg.steps}
    for s in sliders(cfg):
        out[s["name"]] = s["value"]
    return out


def server_boot(first: RunRequest, token: str = "") -> dict[str, Any]:
    """The boot object of the served page: its starting parameters and choices, and the
    session's token, which the page sends with every request to the server
    (:mod:`swarmcomm.view.guard`)."""
    return {"mode": "server", "version": __version__, "params": _params(first),
            "sliders": sliders(first.cfg), "tasks": task_names(), "models": model_names(),
            "trial": None, "token": token}


def file_boot(rec: Recording) -> dict[str, Any]:
    """The boot object of a self-contained file: the trial with its links."""
    req = RunRequest(cfg=rec.cfg, seed=rec.seed, stride=rec.stride)
    return {"mode": "file", "version": __version__, "params": _params(req),
            "sliders": sliders(rec.cfg), "tasks": [rec.cfg.task], "models": [rec.cfg.comm.model],
            "trial": trial_json(rec, links=True)}


def page_html(boot: dict[str, Any]) -> str:
    """The page with everything inline and ``boot`` as JSON."""
    data = json.dumps(boot, separators=(",", ":")).replace("</", "<\\/")
    scripts = "\n".join(_static(s) for s in SCRIPTS)
    parts = {"STYLE": _static("viewer.css"), "SCRIPT": scripts, "BOOT": data}
    # one pass: what is pasted in is never searched again
    return re.sub(r"/\*(STYLE|SCRIPT|BOOT)\*/", lambda m: parts[m.group(1)],
                  _static("viewer.html"))


def write_html(rec: Recording, path: str | Path) -> Path:
    """Write a recording as a self-contained page (plays offline: no server, no network).

    Returns
    -------
    The path written (atomically: a killed write leaves no fragment).
    """
    path = Path(path)
    with atomic_file(path) as tmp:
        tmp.write_text(page_html(file_boot(rec)), encoding="utf-8")
    return path

"""Picks a headless OpenGL backend before anything imports mujoco.

MuJoCo chooses its OpenGL backend from ``MUJOCO_GL`` once, when ``mujoco`` is first imported, so
this module must run first (``envs/__init__.py`` imports it on its first line). When
``MUJOCO_GL`` is unset on Linux and there is no display (neither ``DISPLAY`` nor
``WAYLAND_DISPLAY``), it sets ``MUJOCO_GL=egl``: EGL renders offscreen on a GPU or through Mesa's
llvmpipe on the CPU. If EGL is not available, set ``MUJOCO_GL=osmesa`` (needs libOSMesa) before
starting Python. An explicit ``MUJOCO_GL`` is never overridden.
"""

from __future__ import annotations

import os
import sys

#: The backend chosen when none is set and no display exists.
HEADLESS_BACKEND = "egl"


def default_gl_backend() -> str | None:
    """Sets ``MUJOCO_GL`` to EGL when unset on a display-less Linux; returns the value in force."""
    if (
        "MUJOCO_GL" not in os.environ
        and sys.platform.startswith("linux")
        and not os.environ.get("DISPLAY")
        and not os.environ.get("WAYLAND_DISPLAY")
    ):
        os.environ["MUJOCO_GL"] = HEADLESS_BACKEND
    return os.environ.get("MUJOCO_GL")


default_gl_backend()

"""MJCF assets of Impedance2R, found from an editable install and from a wheel alike."""

from pathlib import Path

ASSETS_DIR = Path(__file__).resolve().parent
ARM_XML = ASSETS_DIR / "impedance2r.xml"

__all__ = ["ARM_XML", "ASSETS_DIR"]

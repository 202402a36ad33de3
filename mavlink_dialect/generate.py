"""Regenerate ``jamming_gripper.py`` from ``jamming_gripper.xml`` with pymavlink's mavgen.

mavgen resolves ``<include>common.xml</include>`` next to the including file, so the
generation runs in a temporary directory holding our XML beside the ``common.xml``
(and its own includes) that ship with the installed pymavlink. Run as
``python -m mavlink_dialect.generate [OUTPUT.py]``.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

import pymavlink
from pymavlink.generator import mavgen

HERE = Path(__file__).resolve().parent
XML = HERE / "jamming_gripper.xml"
MODULE = HERE / "jamming_gripper.py"
_PYMAVLINK_XML_DIR = Path(pymavlink.__file__).resolve().parent / "dialects" / "v20"
_INCLUDED = ("common.xml", "standard.xml", "minimal.xml")


def generate(output: Path) -> Path:
    """Generate the Python 3, MAVLink 2 module for our dialect into ``output``."""
    with tempfile.TemporaryDirectory() as tmp:
        tmpdir = Path(tmp)
        for name in _INCLUDED:
            shutil.copy(_PYMAVLINK_XML_DIR / name, tmpdir / name)
        xml = tmpdir / XML.name
        shutil.copy(XML, xml)
        opts = mavgen.Opts(str(tmpdir / "out.py"), wire_protocol="2.0", language="Python3",
                           validate=True, strict_units=False)
        if not mavgen.mavgen(opts, [str(xml)]):
            msg = f"mavgen failed on {XML}"
            raise RuntimeError(msg)
        shutil.copy(tmpdir / "out.py", output)
    return output


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else MODULE
    print(f"generated {generate(target)}")

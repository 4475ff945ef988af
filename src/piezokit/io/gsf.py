"""Gwyddion Simple Field files (``.gsf``): one image channel, a text header and float32 data.

Layout (Gwyddion user guide, "Simple Field Files"; readable by Gwyddion >= 2.20):

1. the magic line ``Gwyddion Simple Field 1.0`` ended by a line feed;
2. header lines ``Name = value`` ended by a line feed: ``XRes``, ``YRes`` (mandatory, pixels),
   ``XReal``, ``YReal`` (physical size), ``XOffset``, ``YOffset``, ``XYUnits``, ``ZUnits``,
   ``Title``, and any further fields (scan metadata); names are identifiers, values hold no
   line feed and no NUL;
3. one to four NUL bytes, so that the data start at a multiple of 4 bytes;
4. XRes × YRes little-endian IEEE float32 values, row by row.

Row 0 of the data is at ``YOffset`` = y0, as in :class:`~piezokit.scan.imaging.ScanImage`
and :mod:`piezokit.io.gwy`. GSF has no mask: empty (NaN) cells are written as NaN, which
Gwyddion reads as invalid values. Values are rounded to float32 (7 significant digits).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from piezokit.errors import DataError, ParameterError
from piezokit.scan.imaging import ScanImage

MAGIC = b"Gwyddion Simple Field 1.0\n"
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_STANDARD = ("XRes", "YRes", "XReal", "YReal", "XOffset", "YOffset", "XYUnits", "ZUnits", "Title")


def save_gsf(path, image: ScanImage, title: str = "Height", meta: dict | None = None) -> Path:
    """Write ``image`` as a Gwyddion Simple Field file.

    Parameters
    ----------
    path : str or path-like
        Output file (conventionally ``*.gsf``); overwritten.
    image : ScanImage
        The channel; its sizes, offsets and units go to the header.
    title : str
        Channel title.
    meta : dict of str to str, optional
        Further header fields (scan metadata such as the line rate), merged over
        ``image.meta``; names must be identifiers and not one of the standard fields.

    Returns
    -------
    Path
        The written file.
    """
    if not isinstance(image, ScanImage):
        raise ParameterError(f"image: expected a ScanImage, got {type(image).__name__}")
    fields = {"XRes": str(image.nx), "YRes": str(image.ny), "XReal": repr(float(image.xreal)),
              "YReal": repr(float(image.yreal)), "XOffset": repr(float(image.x0)),
              "YOffset": repr(float(image.y0)), "XYUnits": image.units_xy, "ZUnits": image.units_z,
              "Title": title, "Coverage": repr(float(image.coverage))}
    extra = dict(image.meta or {})
    extra.update(meta or {})
    for k, v in extra.items():
        if not isinstance(k, str) or not _NAME.match(k) or k in _STANDARD:
            raise ParameterError(f"meta: field names must be identifiers other than {', '.join(_STANDARD)}, got {k!r}")
        fields[k] = str(v)
    lines = []
    for k, v in fields.items():
        if "\n" in v or "\0" in v:
            raise ParameterError(f"meta: the value of {k!r} holds a line feed or NUL")
        lines.append(f"{k} = {v}\n")
    head = MAGIC + "".join(lines).encode("utf-8")
    head += b"\0" * (4 - len(head) % 4)
    out = Path(os.fspath(path))
    with open(out, "wb") as f:
        f.write(head)
        f.write(np.ascontiguousarray(image.data, dtype="<f4").tobytes())
    return out


def load_gsf(path) -> tuple[ScanImage, str]:
    """Read a Gwyddion Simple Field file.

    Returns
    -------
    (image, title) : tuple
        The :class:`ScanImage` (its ``meta`` holds the non-standard header fields as strings)
        and the channel title (``""`` when the file has none).
    """
    p = Path(os.fspath(path))
    if not p.is_file():
        raise ParameterError(f"path: no such file {str(p)!r}")
    raw = p.read_bytes()
    if not raw.startswith(MAGIC):
        raise DataError(f"path: {str(p)!r} is not a Gwyddion Simple Field file (bad magic line)")
    end = raw.find(b"\0", len(MAGIC))
    if end < 0:
        raise DataError(f"path: {str(p)!r} has no NUL-terminated header")
    fields = {}
    for line in raw[len(MAGIC):end].decode("utf-8", errors="replace").splitlines():
        if not line.strip():
            continue
        name, sep, value = line.partition("=")
        if not sep:
            raise DataError(f"path: header line {line!r} is not 'name = value'")
        fields[name.strip()] = value.strip()
    try:
        nx, ny = int(fields["XRes"]), int(fields["YRes"])
    except (KeyError, ValueError):
        raise DataError(f"path: {str(p)!r} lacks valid XRes/YRes") from None
    start = (end // 4 + 1) * 4
    if len(raw) - start != 4 * nx * ny:
        raise DataError(f"path: expected {4 * nx * ny} data bytes for {nx} x {ny}, got {len(raw) - start}")
    data = np.frombuffer(raw, dtype="<f4", count=nx * ny, offset=start).reshape(ny, nx).astype(np.float64)

    def num(k, default):
        try:
            return float(fields.get(k, default))
        except ValueError:
            raise DataError(f"path: header field {k} = {fields[k]!r} is not a number") from None

    meta = {k: v for k, v in fields.items() if k not in _STANDARD and k != "Coverage"}
    cov = num("Coverage", 1.0 - float(np.isnan(data).mean()))
    img = ScanImage(data=data, xreal=num("XReal", 1.0), yreal=num("YReal", 1.0), x0=num("XOffset", 0.0),
                    y0=num("YOffset", 0.0), units_xy=fields.get("XYUnits", ""), units_z=fields.get("ZUnits", ""),
                    coverage=min(max(cov, 0.0), 1.0), meta=meta or None)
    return img, fields.get("Title", "")

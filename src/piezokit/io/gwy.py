"""Gwyddion native files (``.gwy``) for scan images, through the pure-Python ``gwyfile``.

Layout written (readable by Gwyddion and by :func:`load_gwy`), for channel number N:

- ``/N/data``        GwyDataField: data (yres, xres), xreal, yreal, xoff = x0, yoff = y0,
  si_unit_xy (``"m"``), si_unit_z (``"m"``, ``"A"``, ``"V"``, ...);
- ``/N/data/title``  channel title (the key of the ``images`` dict);
- ``/N/mask``        present only when the image has NaN (empty) cells: 1 on those cells,
  whose data values are written as the mean of the finite cells (Gwyddion does not take NaN);
- ``/N/meta``        GwyContainer of strings: ``coverage``, ``source = piezokit`` and the scan
  metadata (the image's ``meta`` and the ``meta`` argument: line rate, set-point, ...).

Row 0 of the data is at y0, as in :class:`piezokit.scan.imaging.ScanImage`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from piezokit.errors import DataError, ParameterError
from piezokit.scan.imaging import ScanImage


def save_gwy(path, images: "dict[str, ScanImage] | ScanImage", title: str = "Height",
             meta: dict | None = None) -> Path:
    """Write one or more images as channels of a Gwyddion file.

    Parameters
    ----------
    path : str or path-like
        Output file (conventionally ``*.gwy``); overwritten.
    images : ScanImage or dict of str to ScanImage
        Channels, in order; the dict keys are the channel titles.
    title : str
        Title of the channel when ``images`` is a single ScanImage.
    meta : dict of str to str, optional
        Scan metadata (line rate, set-point, ...) stored in every channel's ``/N/meta``,
        merged over each image's own ``meta``.

    Returns
    -------
    Path
        The written file.
    """
    from gwyfile.objects import GwyContainer, GwyDataField

    if isinstance(images, ScanImage):
        images = {title: images}
    if not isinstance(images, dict) or not images:
        raise ParameterError(f"images: expected a ScanImage or a non-empty dict of them, got {type(images).__name__}")
    container = GwyContainer()
    for n, (name, img) in enumerate(images.items()):
        if not isinstance(name, str) or not name:
            raise ParameterError(f"images: channel titles must be non-empty strings, got {name!r}")
        if not isinstance(img, ScanImage):
            raise ParameterError(f"images[{name!r}]: expected a ScanImage, got {type(img).__name__}")
        data = np.array(img.data, dtype=np.float64)
        empty = np.isnan(data)
        if empty.all():
            raise DataError(f"images[{name!r}]: every cell is NaN")
        if empty.any():
            data[empty] = float(data[~empty].mean())
        container[f"/{n}/data"] = GwyDataField(
            data, xreal=float(img.xreal), yreal=float(img.yreal), xoff=float(img.x0), yoff=float(img.y0),
            si_unit_xy=img.units_xy, si_unit_z=img.units_z)
        container[f"/{n}/data/title"] = name
        container.typecodes[f"/{n}/data/title"] = "s"  # gwyfile would store a 1-letter title as a char
        if empty.any():
            container[f"/{n}/mask"] = GwyDataField(
                empty.astype(np.float64), xreal=float(img.xreal), yreal=float(img.yreal),
                xoff=float(img.x0), yoff=float(img.y0), si_unit_xy=img.units_xy, si_unit_z="")
        m = dict(img.meta or {})
        m.update(meta or {})
        for k, v in m.items():
            if not isinstance(k, str) or not isinstance(v, str):
                raise ParameterError(f"meta: expected str keys and values, got {k!r}: {v!r}")
        m.update({"coverage": repr(float(img.coverage)), "source": "piezokit"})
        container[f"/{n}/meta"] = GwyContainer(m, typecodes={k: "s" for k in m})
    out = Path(os.fspath(path))
    with open(out, "wb") as f:
        container.tofile(f)
    return out


def load_gwy(path) -> dict[str, ScanImage]:
    """Read every data channel of a Gwyddion file as :class:`ScanImage`, keyed by title.

    Masked cells (``/N/mask`` = 1) become NaN. Coverage comes from ``/N/meta`` when piezokit
    wrote it, else it is 1 minus the masked share. A repeated title gets a `` (N)`` suffix.
    """
    import gwyfile

    p = Path(os.fspath(path))
    if not p.is_file():
        raise ParameterError(f"path: no such file {str(p)!r}")
    try:
        obj = gwyfile.load(str(p))
    except Exception as exc:  # gwyfile asserts on a bad magic number
        raise DataError(f"path: {str(p)!r} is not a readable Gwyddion file ({type(exc).__name__}: {exc})") from None
    channels = sorted(int(k[1:-len("/data")]) for k in obj.keys()
                      if k.endswith("/data") and k[1:-len("/data")].isdigit())
    out: dict[str, ScanImage] = {}
    for n in channels:
        field = obj[f"/{n}/data"]
        data = np.array(field.data, dtype=np.float64)
        mask = obj.get(f"/{n}/mask")
        masked = np.zeros(data.shape, dtype=bool)
        if mask is not None:
            masked = np.asarray(mask.data) > 0.5
            data[masked] = np.nan
        meta = obj.get(f"/{n}/meta") or {}
        coverage = float(meta["coverage"]) if "coverage" in meta else float(1.0 - masked.mean())
        extra = {str(k): str(v) for k, v in dict(meta).items() if k not in ("coverage", "source")}
        uxy = field.si_unit_xy.unitstr if field.si_unit_xy is not None else ""
        uz = field.si_unit_z.unitstr if field.si_unit_z is not None else ""
        name = str(obj.get(f"/{n}/data/title", f"Channel {n}"))
        if name in out:
            name = f"{name} ({n})"
        out[name] = ScanImage(data=data, xreal=float(field.xreal), yreal=float(field.yreal),
                              x0=float(field.xoff), y0=float(field.yoff), units_xy=uxy, units_z=uz,
                              coverage=min(max(coverage, 0.0), 1.0), meta=extra or None)
    if not out:
        raise DataError(f"path: {str(p)!r} holds no data channel")
    return out

"""Reading the text files a user gives (scenario and design TOML, model JSON) safely.

Every failure becomes one :mod:`piezokit.errors` exception whose message names the file and
what was expected: a missing path, a folder, an unreadable file, bytes that are not UTF-8
text (binary files), invalid TOML or JSON, nesting too deep to parse, an integer too large
for a float, or a ``nan``/``inf`` value (no piezokit setting or model parameter takes one;
JSON's ``NaN``/``Infinity`` literals and overflowing numbers such as ``1e999`` likewise).
A UTF-8 byte-order mark at the start is accepted and removed (editors on Windows write one;
it carries no meaning in UTF-8).
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

from piezokit.errors import ParameterError

#: The UTF-8 byte-order mark (stripped from the start of text files).
BOM = b"\xef\xbb\xbf"

#: Largest text file read whole (bytes); scenario, design and model files are a few kB.
MAX_TEXT_BYTES = 64 * 1024 * 1024


def check_file(path, what: str = "file", error: type[Exception] = ParameterError) -> Path:
    """Return ``path`` as a :class:`~pathlib.Path` if it names an existing regular file.

    Parameters
    ----------
    path : str or Path
        The path given by the user.
    what : str
        What the file is, for the message (``"scenario file"``, ``"model file"``).
    error : type
        Exception class raised (a :mod:`piezokit.errors` type).

    Returns
    -------
    Path

    Raises
    ------
    error
        When the path does not exist, is a folder or is not a regular file.
    """
    p = Path(path)
    name = str(p) if len(str(p)) <= 200 else str(p)[:200] + "..."
    try:
        if p.is_dir():
            raise error(f"{what} {name!r}: is a folder, expected a file")
        if not p.exists():
            raise error(f"{what} {name!r}: the file does not exist")
        if not p.is_file():
            raise error(f"{what} {name!r}: not a regular file")
    except OSError as exc:  # name too long, permission denied on a parent folder, ...
        raise error(f"{what} {name!r}: {exc.strerror or exc}") from None
    except ValueError as exc:  # an embedded NUL character
        raise error(f"{what} {name!r}: not a valid path ({exc})") from None
    return p


def read_bytes(path, what: str = "file", error: type[Exception] = ParameterError) -> bytes:
    """Bytes of the file at ``path``, with the checks of :func:`check_file`.

    Parameters
    ----------
    path : str or Path
        File to read.
    what : str
        What the file is, for the message.
    error : type
        Exception class raised.

    Returns
    -------
    bytes
    """
    p = check_file(path, what, error)
    try:
        if p.stat().st_size > MAX_TEXT_BYTES:
            raise error(f"{what} {str(p)!r}: {p.stat().st_size} bytes, larger than the "
                        f"{MAX_TEXT_BYTES // 2**20} MiB expected of a text file")
        return p.read_bytes()
    except OSError as exc:
        raise error(f"{what} {str(p)!r}: cannot be read ({exc.strerror or exc})") from None


def decode_text(raw: bytes, label: str, error: type[Exception] = ParameterError) -> str:
    """Decode UTF-8 bytes (a leading byte-order mark removed); refuse binary data.

    Parameters
    ----------
    raw : bytes
        Contents of a file.
    label : str
        Name of the file for the message (already quoted as wanted).
    error : type
        Exception class raised.

    Returns
    -------
    str

    Raises
    ------
    error
        When the bytes are not UTF-8 or hold a NUL byte (a binary file).
    """
    if raw.startswith(BOM):
        raw = raw[len(BOM):]
    nul = raw.find(b"\x00")
    if nul >= 0:
        raise error(f"{label}: not a text file (NUL byte at offset {nul}); expected UTF-8 text")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{label}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
                    "save the file as UTF-8") from None


def read_text(path, what: str = "file", error: type[Exception] = ParameterError) -> str:
    """Text of a UTF-8 file (byte-order mark removed), every failure one ``error``.

    Parameters
    ----------
    path : str or Path
        File to read.
    what : str
        What the file is, for the message.
    error : type
        Exception class raised.

    Returns
    -------
    str
    """
    return decode_text(read_bytes(path, what, error), f"{what} {str(path)!r}", error)


def parse_toml(text: str, label: str, error: type[Exception] = ParameterError) -> dict:
    """Parse TOML text; a syntax error, deep nesting or a huge integer raise ``error``.

    Parameters
    ----------
    text : str
        TOML document.
    label : str
        Name of the document for the message.
    error : type
        Exception class raised.

    Returns
    -------
    dict
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{label}: not valid TOML ({exc})") from None
    except RecursionError:
        raise error(f"{label}: not valid TOML (arrays or tables nested too deeply)") from None
    except ValueError as exc:  # int('1' * 5000): too many digits
        raise error(f"{label}: not valid TOML ({exc})") from None
    _check_numbers(data, "", label, error)
    return data


def _check_numbers(value, key: str, label: str, error: type[Exception]) -> None:
    """Refuse nan, inf and integers that no float can hold: no piezokit setting takes them."""
    if isinstance(value, dict):
        for k, v in value.items():
            _check_numbers(v, f"{key}.{k}" if key else str(k), label, error)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_numbers(v, f"{key}[{i}]", label, error)
    elif isinstance(value, float) and not math.isfinite(value):
        raise error(f"{label}: {key or 'value'}: expected a finite number, got {value}")
    elif isinstance(value, int) and not isinstance(value, bool) and abs(value) > _MAX_INT:
        raise error(f"{label}: {key or 'value'}: number too large ({len(str(abs(value)))} digits)")


#: Largest integer accepted in a TOML or JSON file (about the largest float, 1.8e308).
_MAX_INT = int(1.7e308)


def read_toml(path, what: str = "file", error: type[Exception] = ParameterError) -> dict:
    """Read and parse a TOML file (see :func:`read_text` and :func:`parse_toml`).

    Parameters
    ----------
    path : str or Path
        File to read.
    what : str
        What the file is, for the message.
    error : type
        Exception class raised.

    Returns
    -------
    dict
    """
    return parse_toml(read_text(path, what, error), f"{what} {str(path)!r}", error)


def _no_constant(name: str):
    raise ValueError(f"{name} is not a number in JSON")


def read_json(path, what: str = "file", error: type[Exception] = ParameterError):
    """Read and parse a JSON file; ``NaN``/``Infinity`` literals and overflowing numbers refused.

    Parameters
    ----------
    path : str or Path
        File to read.
    what : str
        What the file is, for the message.
    error : type
        Exception class raised.

    Returns
    -------
    object
        The parsed JSON value (its type is the caller's to check).
    """
    label = f"{what} {str(path)!r}"
    text = read_text(path, what, error)
    try:
        return json.loads(text, parse_constant=_no_constant, parse_float=_finite_float, parse_int=_float_sized_int)
    except json.JSONDecodeError as exc:
        raise error(f"{label}: not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})") from None
    except RecursionError:
        raise error(f"{label}: not valid JSON (arrays or objects nested too deeply)") from None
    except ValueError as exc:  # a NaN literal, 1e999, or an integer of > 4300 digits
        raise error(f"{label}: not valid JSON ({exc})") from None


def _finite_float(s: str) -> float:
    v = float(s)
    if v in (float("inf"), float("-inf")):
        raise ValueError(f"number {s[:30]} overflows a float")
    return v


def _float_sized_int(s: str) -> int:
    v = int(s)
    if abs(v) > _MAX_INT:
        raise ValueError(f"integer of {len(s)} digits is too large")
    return v

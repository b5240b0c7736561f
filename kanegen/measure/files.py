"""Measurement files: reading and checking a record against the model it is compared with.

Fixed formats, SI units, angles in rad:

* time domain: CSV with header ``t,<channel>,...``; t in s, uniformly sampled, increasing;
* frequency domain: CSV with header ``f,<channel>.re,<channel>.im,...``; f in Hz; each channel
  one complex transfer function, named ``OUTPUT/INPUT`` (or ``OUTPUT`` when the model has one
  input).

A channel is a model coordinate, its rate ``<coordinate>_rate`` (as ``kanegen simulate --csv``
writes it) or an ``[[output]]`` the model file defines. Columns named after
a model input (a load, ``ground_acceleration``) are measured inputs: they drive the simulation.
Files stream through NumPy's parser; every problem is one error naming the file, line and
column."""
from __future__ import annotations

import csv
import io
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..atomic import write_atomic
from ..errors import InputError, did_you_mean

MIN_SAMPLES = 16
MAX_ANGLE_RAD = 50.0   # larger angle samples almost always mean degrees were written


@dataclass
class Measurement:
    """Measured data: ``x`` is t (s) or f (Hz); ``channels`` name -> samples (complex for FRF
    data); ``inputs`` measured input channels name -> samples."""
    kind: str                    # "time" or "frequency"
    x: np.ndarray
    channels: dict
    inputs: dict = field(default_factory=dict)
    source: str = ""


def measurement_error(source, message, column=None, line=None):
    where = source
    if line is not None:
        where += f": line {line}"
    if column is not None:
        where += f": column '{column}'"
    return InputError(f"{where}: {message}")


def _open_text(path: Path, src: str):
    """The measurement file as a text stream: a UTF-8 or UTF-16 byte-order mark is honoured,
    UTF-16 without one is recognised by its NUL bytes, other text is read as UTF-8 and, if it
    is not, as Latin-1 (the numbers are ASCII either way; only header names could differ)."""
    import io
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise InputError(f"{src}: cannot read measurement file: {exc.strerror}") from None
    head = fh.read(4096)
    fh.seek(0)
    if head.startswith(b"\xef\xbb\xbf"):
        encoding = "utf-8-sig"
    elif head.startswith((b"\xff\xfe", b"\xfe\xff")):
        encoding = "utf-16"
    elif head.count(b"\0") > len(head) // 4:
        encoding = "utf-16-le" if head[1:2] == b"\0" else "utf-16-be"
    elif b"\0" in head:
        fh.close()
        raise InputError(f"{src}: not a text file (NUL bytes); expected a CSV in UTF-8")
    else:
        try:
            head.decode("utf-8")
            encoding = "utf-8"
        except UnicodeDecodeError as exc:
            # a multi-byte character cut by the 4096-byte window is still UTF-8
            encoding = "utf-8" if exc.start >= len(head) - 3 else "latin-1"
    return io.TextIOWrapper(fh, encoding=encoding, newline=""), encoding


def _last_digit(cell: str) -> float:
    """The value of one unit in the last printed digit of a number's text (0.0013 -> 1e-4)."""
    text = cell.strip().lower()
    mantissa, _, exponent = text.partition("e")
    decimals = len(mantissa.partition(".")[2])
    try:
        return 10.0 ** (int(exponent or 0) - decimals)
    except (ValueError, OverflowError):
        return 0.0


PROGRESS_BYTES = 16 << 20   # report progress every 16 MB of a large file


def _read_table(path: Path, src: str, progress=None):
    """(header, values array, unit of the first column's last printed digit).

    Large files stream through NumPy's C parser in blocks (a 200 MB file in seconds, in about
    the memory of its values); a file it cannot parse is read again line by line for an
    error that names the line and the column."""
    fh, encoding = _open_text(path, src)
    size = path.stat().st_size
    sample = []        # the first lines, for the time column's printed precision
    with fh:
        header = _read_header(fh, src, encoding)
        arr = _stream_values(fh, header, src, encoding, size, progress, sample)
    if arr is None:          # locate the problem exactly
        _locate_bad_cell(path, src, encoding, header)
    if progress is not None:
        progress(1.0)
    try:
        rows = [r for r in csv.reader(sample) if r and any(c.strip() for c in r)]
    except csv.Error:
        rows = []
    digit = max((_last_digit(r[0]) for r in rows), default=0.0)
    return header, arr, digit


def _read_header(fh, src, encoding) -> list:
    """The column names of the first non-empty line."""
    try:
        first = fh.readline()
        while first and not first.strip():
            first = fh.readline()
    except UnicodeDecodeError:
        raise _undecodable(src, encoding) from None
    if not first.strip():
        raise measurement_error(src, "empty file; expected a header 't,<channel>,...' or "
                                "'f,<ch>.re,<ch>.im'")
    try:
        return [h.strip() for h in next(csv.reader([first]))]
    except csv.Error as exc:
        raise InputError(f"{src}: line 1: not a CSV header ({exc})") from None


def _stream_values(fh, header, src, encoding, size, progress, sample):
    """The values (rows x columns) through NumPy's parser, reporting progress; None when the
    text is not a clean table of numbers."""
    done = 0

    def lines():
        nonlocal done
        count = 0
        for line in fh:
            if len(sample) < 2000:
                sample.append(line)
            count += len(line)
            if progress is not None and count - done >= PROGRESS_BYTES:
                done = count
                progress(min(count / max(size, 1), 1.0))
            if line.strip():
                yield line
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")     # an empty body is reported below
            arr = np.loadtxt(lines(), delimiter=",", dtype=float, ndmin=2, comments=None,
                             encoding=None)
        if arr.size and arr.shape[1] != len(header):
            return None
        return arr.reshape(-1, len(header))
    except UnicodeDecodeError:
        raise _undecodable(src, encoding) from None
    except ValueError:
        return None


def _locate_bad_cell(path, src, encoding, header):
    """Read the file line by line and raise the error naming the first bad line and column."""
    fh, _ = _open_text(path, src)
    try:
        with fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except UnicodeDecodeError:
        raise _undecodable(src, encoding) from None
    except csv.Error as exc:
        raise InputError(f"{src}: not a CSV file ({exc})") from None
    _check_rows(src, header, rows[1:])
    raise measurement_error(src, "cannot read the numbers (unexpected format)")


def _undecodable(src, encoding):
    return InputError(f"{src}: cannot decode the file as {encoding}; save it as UTF-8")


def _check_rows(src, header, rows):
    """Raise the first problem of a table read line by line, with its line and column."""
    for ln, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise measurement_error(src, f"expected {len(header)} values, got {len(row)}", line=ln)
        for col, cell in zip(header, row, strict=False):
            cell = cell.strip()
            if not cell:
                raise measurement_error(src, "NaN or empty value", col, ln)
            try:
                float(cell)
            except ValueError:
                raise measurement_error(src, f"'{cell[:40]}' is not a number", col, ln) from None


def read_measurement(path, model, progress=None) -> Measurement:
    """Read and check a measurement CSV against a compiled model's channels.

    ``progress``: optional callable taking the fraction read (0..1), called every 16 MB.
    A time column printed with few decimals (a 3 kHz record at 7 decimals) is uniform when
    its steps agree within that printed precision; it is then replaced by the exact grid."""
    path = Path(path)
    src = str(path)
    if path.is_dir():
        raise InputError(f"{src}: is a folder; expected a measurement CSV file")
    header, arr, t_digit = _read_table(path, src, progress)
    _check_columns(src, header, arr)
    kind = "time" if header[0] == "t" else "frequency"
    x = _sample_axis(src, header[0], arr[:, 0], t_digit)
    if kind == "time":
        channels, inputs = _time_channels(src, model, header, arr)
    else:
        channels, inputs = _frequency_channels(src, model, header, arr), {}
        if np.any(x < 0):
            raise measurement_error(src, "frequencies must be >= 0 Hz", "f")
    if not channels:
        raise measurement_error(src, "no model channel among the columns (only inputs?)")
    return Measurement(kind, x, channels, inputs, src)


def _check_columns(src, header, arr):
    """A first column t or f, no column twice, enough samples, every value a number."""
    if header[0] not in ("t", "f"):
        raise measurement_error(
            src, f"first column must be 't' (s) or 'f' (Hz), got '{header[0][:40]}'", line=1)
    if len(set(header)) != len(header):
        dup = next(h for h in header if header.count(h) > 1)
        raise measurement_error(src, "column appears twice", dup, 1)
    if arr.shape[0] < MIN_SAMPLES:
        raise measurement_error(
            src, f"only {arr.shape[0]} samples; at least {MIN_SAMPLES} are needed")
    for j, col in enumerate(header):
        bad = np.where(~np.isfinite(arr[:, j]))[0]
        if len(bad) == arr.shape[0]:
            raise measurement_error(src, "column is empty (no numeric values)", col)
        if len(bad):
            raise measurement_error(src, "NaN or empty value", col, int(bad[0]) + 2)


def _sample_axis(src, name, x, t_digit):
    """The strictly increasing first column; a time column uniform within its printed
    precision (``t_digit``, s) becomes the exact uniform grid."""
    d = np.diff(x)
    if np.any(d <= 0):
        k = int(np.argmax(d <= 0))
        raise measurement_error(
            src, f"'{name}' must increase strictly (value {x[k + 1]:g} after {x[k]:g})", name,
            k + 3)
    if name != "t":
        return x
    step = (x[-1] - x[0]) / (len(x) - 1)
    # each printed time is rounded by up to half its last digit: steps differ by up to one
    tol = 1e-6 * step + 1e-12 + min(1.01 * t_digit, 0.25 * step)
    dev = np.abs(d - step)
    if dev.max() > tol:
        k = int(np.argmax(dev))
        raise measurement_error(
            src, f"time is not uniformly sampled (step {d[k]:g} s at line {k + 3}, mean step "
                 f"{step:g} s); resample to a uniform grid", "t", k + 3)
    return x[0] + step * np.arange(len(x))


def _time_channels(src, model, header, arr) -> tuple:
    """(channels, measured inputs) of a time record: every column a model channel or input."""
    known = channel_names(model)
    channels, inputs = {}, {}
    for j, col in enumerate(header[1:], start=1):
        if col in model.inputs:
            inputs[col] = arr[:, j]
        elif col in known:
            channels[col] = arr[:, j]
            peak = np.max(np.abs(arr[:, j]))
            if col in model.coordinates and is_angle_coordinate(model, col) \
                    and peak > MAX_ANGLE_RAD:
                raise measurement_error(
                    src, f"angle channel reaches {peak:.4g} rad; angles must be in rad (were "
                         "degrees written?)", col)
        else:
            raise measurement_error(
                src, f"unknown channel{did_you_mean(col, known + model.inputs)}; "
                     f"channels of model '{model.name}': coordinates "
                     f"{', '.join(model.coordinates[:12])}"
                     f"{'...' if len(model.coordinates) > 12 else ''} and their rates "
                     f"(<coordinate>{RATE_SUFFIX}); outputs "
                     f"{', '.join(model.outputs) or 'none'}; inputs "
                     f"{', '.join(model.inputs) or 'none'}", col, 1)
    return channels, inputs


def _frequency_channels(src, model, header, arr) -> dict:
    """The complex transfer functions of a frequency record, from '<channel>.re/.im' pairs."""
    names = {}
    for j, col in enumerate(header[1:], start=1):
        if not (col.endswith(".re") or col.endswith(".im")):
            raise measurement_error(src, "frequency-domain columns are '<channel>.re' and "
                                    "'<channel>.im'", col, 1)
        names.setdefault(col[:-3], {})[col[-2:]] = arr[:, j]
    channels = {}
    for name, parts in names.items():
        if set(parts) != {"re", "im"}:
            raise measurement_error(src, "needs both .re and .im columns", name, 1)
        frf_channel(model, name, src)   # checks the output and input names
        channels[name] = parts["re"] + 1j * parts["im"]
    return channels


def is_angle_coordinate(model, coordinate) -> bool:
    kinds = model.metadata.get("coordinate_kinds", [])
    i = model.coordinates.index(coordinate)
    return i < len(kinds) and kinds[i] == "r"


RATE_SUFFIX = "_rate"   # <coordinate>_rate: its time derivative, as kanegen simulate writes it


def channel_names(model) -> list:
    """The channels a record of the model can hold: its coordinates, their rates
    (``<coordinate>_rate``, m/s or rad/s, the columns ``kanegen simulate --csv`` writes) and
    its ``[[output]]`` names."""
    return (list(model.coordinates) + [c + RATE_SUFFIX for c in model.coordinates]
            + list(model.outputs))


def rate_of(model, name) -> str | None:
    """The coordinate whose rate the channel ``name`` is, or None."""
    if name.endswith(RATE_SUFFIX) and name not in model.coordinates \
            and name not in model.outputs and name[:-len(RATE_SUFFIX)] in model.coordinates:
        return name[:-len(RATE_SUFFIX)]
    return None


def frf_channel(model, name, src=""):
    """'OUTPUT/INPUT' (or 'OUTPUT' for a one-input model) -> (output, input)."""
    if "/" in name:
        out, inp = name.split("/", 1)
    elif len(model.inputs) == 1:
        out, inp = name, model.inputs[0]
    else:
        raise measurement_error(src, f"name FRF channels OUTPUT/INPUT (the model has inputs "
                    f"{', '.join(model.inputs) or 'none'})", name, 1)
    if out not in channel_names(model):
        raise measurement_error(
            src, f"unknown output '{out}'{did_you_mean(out, channel_names(model))}",
                    name, 1)
    if inp not in model.inputs:
        raise measurement_error(
            src, f"unknown input '{inp}'{did_you_mean(inp, model.inputs)}", name, 1)
    return out, inp


def write_measurement(data: Measurement, path) -> Path:
    """Write a record as the CSV :func:`read_measurement` reads: ``t,<input>...,<channel>...``
    (time) or ``f,<channel>.re,<channel>.im,...`` (transfer functions), 17 significant digits,
    through a temporary file (a reader never sees half a file)."""
    path = Path(path)
    if data.kind == "frequency":
        cols = [data.x] + [part for H in data.channels.values() for part in (H.real, H.imag)]
        header = ["f"] + [f"{c}.{p}" for c in data.channels for p in ("re", "im")]
    else:
        cols = [data.x, *data.inputs.values(), *(np.real(v) for v in data.channels.values())]
        header = ["t", *data.inputs, *data.channels]
    text = io.StringIO()
    np.savetxt(text, np.column_stack(cols), delimiter=",", comments="", header=",".join(header),
               fmt="%.17g")
    return write_atomic(path, text.getvalue())

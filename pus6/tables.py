"""Time-series tables as CSV files: the column-naming convention and the writer.

A table column holding component ``j`` (1-based) of a vector quantity ``q`` is named
``q[j]``: a pose is stored as ``x[1]`` ... ``x[6]``, actuator forces as ``tau[1]`` ...
``tau[6]``. A scalar quantity such as ``time`` keeps its plain name. Values are written in
Python's shortest round-trip representation, so reading a file back gives the very same
floats. :func:`read_csv` reads named columns back with errors that name the file, the line
and the column; :func:`read_input_text` reads any input file with the same kind of errors.
"""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .errors import ScenarioError

__all__ = ["indexed_names", "matrix_names", "write_csv", "read_csv", "read_input_text"]


def indexed_names(prefix: str, count: int = 6) -> list[str]:
    """Column names ``prefix[1]`` ... ``prefix[count]`` of a vector quantity.

    Parameters
    ----------
    prefix : str
        Name of the quantity, e.g. ``"x"`` or ``"tau"``.
    count : int
        Number of components.

    Returns
    -------
    list of str
        For example ``["x[1]", ..., "x[6]"]``.
    """
    return [f"{prefix}[{j}]" for j in range(1, count + 1)]


def matrix_names(prefix: str, rows: int, columns: int = 6) -> list[str]:
    """Names ``prefix[j,i]`` (1-based) of a (rows, columns) quantity, row by row (as an FMU names the elements
    of an array variable).

    For example ``matrix_names("c", 2, 2)`` is ``["c[1,1]", "c[1,2]", "c[2,1]", "c[2,2]"]``.
    """
    return [f"{prefix}[{j},{i}]" for j in range(1, rows + 1) for i in range(1, columns + 1)]


def write_csv(path: str | Path, columns: Mapping[str, np.ndarray]) -> Path:
    """Write equally long columns to a CSV file with a one-line header.

    Parameters
    ----------
    path : str or pathlib.Path
        File to create (overwritten if it exists); its folder must exist.
    columns : mapping of str to numpy.ndarray
        Quantity name to values, in column order. An array of shape (N,) becomes one column
        with that name; an array of shape (N, k) becomes ``k`` columns named by
        :func:`indexed_names`.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    ValueError
        If the columns do not all have the same number of rows or one has more than 2 dimensions.
    """
    header: list[str] = []
    blocks: list[np.ndarray] = []
    for name, values in columns.items():
        block = np.asarray(values, dtype=float)
        if block.ndim == 1:
            header.append(name)
            block = block[:, None]
        elif block.ndim == 2:
            header.extend(indexed_names(name, block.shape[1]))
        else:
            raise ValueError(f"column {name!r} must have 1 or 2 dimensions, got shape {block.shape}")
        blocks.append(block)
    if len({block.shape[0] for block in blocks}) > 1:
        lengths = {name: np.shape(values)[0] for name, values in columns.items()}
        raise ValueError(f"columns must have the same number of rows, got {lengths}")
    table = np.hstack(blocks)
    path = Path(path)
    lines = [",".join(header)]
    lines.extend(",".join(map(repr, row)) for row in table.tolist())
    path.write_text("\n".join(lines) + "\n")
    return path


def read_input_text(path: str | Path, what: str) -> str:
    """The text of an input file (scenario, trajectory, disturbance).

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    what : str
        What the file holds, for messages (``"scenario file"``).

    Raises
    ------
    ScenarioError
        ``"<path>: <what> not found"``, or ``"<path>: cannot read <what>: <reason>"`` when it
        cannot be read or is not UTF-8 text.
    """
    try:
        return Path(path).read_text()
    except FileNotFoundError:
        raise ScenarioError(f"{path}: {what} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read {what}: {exc}") from None


#: Delimiters of other CSV dialects (semicolons, from a spreadsheet that writes decimal commas;
#: tabs), with the words a message names them by.
_OTHER_DELIMITERS = {";": "';'", "\t": "a tab"}


def _check_delimiter(path: Path, what: str, header: list[str]) -> None:
    """Raise for a header read as one cell that holds another delimiter: the file is not
    comma-separated (said so, rather than every column reported missing)."""
    if len(header) != 1:
        return
    for delimiter, named in _OTHER_DELIMITERS.items():
        if delimiter in header[0]:
            raise ScenarioError(f"{path}: {what} uses {named} as the delimiter; pus6 reads comma-separated values")


def read_csv(
    path: str | Path, required: Sequence[str], what: str = "table", optional: Sequence[Sequence[str]] = ()
) -> tuple[dict[str, np.ndarray], list[int]]:
    """Read numeric columns by name from a CSV file whose first non-blank line is a header.

    Columns neither required nor optional are ignored; blank lines are skipped. Meant for
    small input files (trajectories, disturbances); it checks every cell.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file.
    required : sequence of str
        Names of the columns that must be present, e.g. ``["time", *indexed_names("wrench")]``.
    what : str
        What the file holds, for messages (``"disturbance file"``).
    optional : sequence of sequences of str
        Groups of columns read all or none, e.g. ``[indexed_names("x_dot")]``; a group with
        some but not all of its columns in the header is an error.

    Returns
    -------
    columns : dict of str to numpy.ndarray
        Each required column and each column of the optional groups present, shape (N,).
    line_numbers : list of int
        File line (1-based) of each of the N data rows.

    Raises
    ------
    ScenarioError
        If the file is missing or unreadable, empty, separates its header with ``;`` or tabs
        instead of commas (named as such), lacks or duplicates a column it reads, has an optional
        group only in part, a row of the wrong length or a cell that is not a number. The message
        names the file, the line and the column.
    """
    path = Path(path)
    text = read_input_text(path, what)
    numbered = enumerate(csv.reader(text.splitlines()), start=1)
    rows = [(number, row) for number, row in numbered if any(cell.strip() for cell in row)]
    if not rows:
        raise ScenarioError(f"{path}: {what} is empty; expected a header line naming {', '.join(required)}")
    header = [cell.strip() for cell in rows[0][1]]
    _check_delimiter(path, what, header)
    wanted = list(required)
    for group in optional:
        present = [name for name in group if name in header]
        if present and len(present) < len(group):
            absent = [name for name in group if name not in header]
            raise ScenarioError(
                f"{path}: missing column(s) {', '.join(absent)}; give all of {', '.join(group)} or none"
            )
        wanted.extend(present)
    duplicates = sorted({name for name in wanted if header.count(name) > 1})
    if duplicates:
        raise ScenarioError(f"{path}: duplicate column(s) {', '.join(duplicates)}")
    missing = [name for name in required if name not in header]
    if missing:
        raise ScenarioError(
            f"{path}: missing column(s) {', '.join(missing)}; the header must name {', '.join(required)}"
        )
    index = {name: header.index(name) for name in wanted}
    data = rows[1:]
    columns = {name: np.empty(len(data)) for name in wanted}
    for k, (number, row) in enumerate(data):
        if len(row) != len(header):
            raise ScenarioError(f"{path}, line {number}: expected {len(header)} values, got {len(row)}")
        for name, j in index.items():
            try:
                columns[name][k] = float(row[j])
            except ValueError:
                raise ScenarioError(f"{path}, line {number}, column {name}: not a number: {row[j].strip()!r}") from None
    return columns, [number for number, _ in data]

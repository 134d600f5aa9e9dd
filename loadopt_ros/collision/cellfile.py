"""The cell file: the cell's static obstacles (``cell_obstacles_file``), read so that a DDS peer
who names any path learns nothing of the file.

A cell file is YAML (or JSON; aliases refused, ``yamltext``) with one key, ``obstacles``: a list
in the task file's form (``obstacles.obstacle_from_dict``, docs/collision.md). It is read only if
it is a regular file of at most ``max_bytes`` bytes (opened ``O_NONBLOCK``, checked with
``fstat``: a FIFO never blocks, a device or a /proc file is never read), and parsed only after a
streaming count of its values (``yamltext.check_shape``) has found at most ``MAX_OBSTACLES``
entries in every list or mapping, at most ``MAX_DEPTH`` nested collections and at most
``MAX_VALUES`` values: a file of 50,000 obstacles is refused at its 257th, a 100,000-deep nesting
at its 9th level, each with the one refusal text of a bad cell file.
"""

from typing import Tuple

from ..exceptions import InvalidTask
from .obstacles import MAX_OBSTACLES, Obstacle


def _plain(text: str, limit: int = 256) -> str:
    return text if len(text) <= limit else text[:limit] + f"…({len(text) - limit} more characters)"


CELL_KEYS = ("obstacles",)
MAX_DEPTH = 8  # nested collections: the file, obstacles, an obstacle, its lists (4 used)
MAX_VALUES = MAX_OBSTACLES * (MAX_OBSTACLES + 64)  # values of a file (a full cell has fewer)


def read_cell_file(path: str, max_bytes: int, detail: bool = False) -> Tuple[Obstacle, ...]:
    """The obstacles of a cell file: YAML (or JSON, aliases refused: ``yamltext``) with one key,
    ``obstacles``, a list in the task file's form (``collision.obstacle_from_dict``,
    docs/collision.md). The file must be a regular file of at most ``max_bytes`` bytes.

    A DDS peer may name any path, so by default every reason (missing, unreadable, special,
    too large, not UTF-8, not YAML, not a cell file, a bad obstacle) raises the one InvalidTask
    text ``cell_file_refusal``, which echoes nothing of the file: a peer learns only whether a
    path holds a valid cell file. ``detail=True`` (the operator, ``loadopt cell FILE``) names the
    reason and the bad value."""
    try:
        return _read_cell(path, max_bytes)
    except InvalidTask:
        if detail:
            raise
        raise InvalidTask(cell_file_refusal(path, max_bytes)) from None


def cell_file_refusal(path: str, max_bytes: int) -> str:
    """The one refusal text of a cell file a peer named (``read_cell_file``)."""
    return (
        f"cell_obstacles_file {_plain(path)!r} is not a readable cell file (a regular "
        f"UTF-8 YAML file of at most {max_bytes} bytes holding only the key 'obstacles', a list "
        "of valid obstacles; docs/collision.md); `loadopt cell FILE` on the node's host names "
        "the reason"
    )


def _read_bounded(path: str, max_bytes: int, where: str) -> bytes:
    """The bytes of a regular file of at most ``max_bytes`` (``boundedfile.read_bounded``:
    O_NONBLOCK, a FIFO never blocks), InvalidTask naming ``where`` otherwise."""
    from .. import boundedfile

    try:
        return boundedfile.read_bounded(path, max_bytes)
    except boundedfile.FileRefused as exc:
        texts = {
            "special": f"{where} is not a regular file",
            "empty": f"{where} is empty",
            "too_large": f"{where} has {exc.size} bytes: at most {max_bytes}",
            "grew": f"{where} has more than {max_bytes} bytes",
        }
        raise InvalidTask(texts[exc.kind]) from None
    except (OSError, ValueError) as exc:
        raise InvalidTask(
            f"cannot read {where}: {getattr(exc, 'strerror', None) or exc}"
        ) from None


def _read_cell(path: str, max_bytes: int) -> Tuple[Obstacle, ...]:
    """``read_cell_file`` with the detailed reasons."""
    import yaml

    from .. import yamltext
    from .obstacles import obstacle_from_dict

    where = f"cell_obstacles_file {_plain(path)!r}"
    data = _read_bounded(path, max_bytes, where)
    try:
        text = data.decode("utf-8")
        yamltext.check_shape(text, MAX_DEPTH, MAX_OBSTACLES, MAX_VALUES)
        d = yamltext.load(text)
    except UnicodeDecodeError:
        raise InvalidTask(f"{where} is not UTF-8 text") from None
    except yamltext.ShapeRefused as exc:
        raise InvalidTask(
            f"{where} has {exc} (counted before parsing; a cell file holds at most "
            f"{MAX_OBSTACLES} obstacles, {MAX_DEPTH} levels, {MAX_VALUES} values)"
        ) from None
    except yaml.YAMLError as exc:
        raise InvalidTask(f"{where} is not valid YAML: {yamltext.describe_error(exc)}") from None
    if not isinstance(d, dict):
        raise InvalidTask(f"{where} must be a mapping with the key 'obstacles'")
    extra = [k for k in d if k not in CELL_KEYS]
    if extra:
        raise InvalidTask(
            f"{where}: unknown key {_plain(str(extra[0]), 64)!r}; allowed {list(CELL_KEYS)}"
        )
    obs = d.get("obstacles") or []
    if not isinstance(obs, list):
        raise InvalidTask(f"{where}: obstacles must be a list of mappings")
    if len(obs) > MAX_OBSTACLES:
        raise InvalidTask(f"{where}: {len(obs)} obstacles, at most {MAX_OBSTACLES}")
    try:
        out = tuple(obstacle_from_dict(o, i) for i, o in enumerate(obs))
    except InvalidTask as exc:
        raise InvalidTask(f"{where}: {exc}") from None
    ids = [ob.id for ob in out]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        shown = ", ".join(repr(_plain(i, 64)) for i in dup[:8])
        raise InvalidTask(f"{where}: the obstacle ids [{shown}] are used more than once")
    return out

"""Message types for bags: the Jazzy typestore plus this project's own interfaces.

Bags store each topic's message definition next to its data, so a bag opens in
``ros2 bag``, Foxglove and the ``mcap`` tools without our packages installed. The
definitions come from a rosbags :class:`~rosbags.typesys.store.Typestore`: the standard
Jazzy types, plus the ``.msg``/``.srv`` files of ``pioneer_push_predictor_interfaces``,
plus anything a caller can look up (the ROS layer finds installed ``.msg`` files).

Type names are ROS 2 style: ``package/msg/Name`` and, for services,
``package/srv/Name_Request``, ``package/srv/Name_Response``, ``package/srv/Name_Event``.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import TypesysError
from rosbags.typesys.store import Typestore

from pioneer_push_predictor.bags.errors import BagError

INTERFACES_PACKAGE = "pioneer_push_predictor_interfaces"
_SERVICE_SEPARATOR = "---"
_SERVICE_EVENT_INFO = "service_msgs/msg/ServiceEventInfo"

#: Where the interfaces' ``msg/`` and ``srv/`` folders are looked for, in order: the
#: source tree next to this package, then an installed share directory.
INTERFACE_DIRS: tuple[Path, ...] = (
    Path(__file__).resolve().parents[2] / "interfaces",
    Path(sys.prefix) / "share" / INTERFACES_PACKAGE,
)

#: ``lookup(typename) -> .msg text or None``: how unknown types are found.
MsgLookup = Callable[[str], "str | None"]


def make_typestore(
    interface_dirs: Iterable[Path] = INTERFACE_DIRS,
    package: str = INTERFACES_PACKAGE,
) -> Typestore:
    """A fresh Jazzy typestore that also knows ``package``'s messages and services.

    The first of ``interface_dirs`` that has a ``msg/`` or ``srv/`` folder is used; when
    none has, the standard types alone are returned.
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    for folder in interface_dirs:
        if (folder / "msg").is_dir() or (folder / "srv").is_dir():
            store.register(interface_types(folder, package))
            break
    return store


def interface_types(folder: Path, package: str) -> dict:
    """The rosbags type definitions of ``folder/msg/*.msg`` and ``folder/srv/*.srv``."""
    types: dict = {}
    try:
        for path in sorted((folder / "msg").glob("*.msg")):
            text = path.read_text(encoding="utf-8")
            types.update(get_types_from_msg(text, f"{package}/msg/{path.stem}"))
        for path in sorted((folder / "srv").glob("*.srv")):
            text = path.read_text(encoding="utf-8")
            types.update(service_types(text, package, path.stem))
    except (OSError, TypesysError) as err:
        msg = f"cannot read the interface definitions in {folder}: {err}"
        raise BagError(msg) from err
    return types


def service_types(text: str, package: str, name: str) -> dict:
    """Request, Response and Event types of one ``.srv`` definition (Jazzy layout).

    rosbags parses ``.msg`` text only into ``package/msg/...`` names, so the halves are
    parsed under a placeholder name and renamed into ``package/srv/...``.
    """
    lines = text.splitlines()
    try:
        cut = next(i for i, line in enumerate(lines) if line.strip() == _SERVICE_SEPARATOR)
    except StopIteration:
        msg = f"{package}/srv/{name}: no '{_SERVICE_SEPARATOR}' line between request and response"
        raise BagError(msg) from None
    halves = {"Request": "\n".join(lines[:cut]), "Response": "\n".join(lines[cut + 1 :])}
    placeholder = {part: f"{package}/msg/{name}_{part}" for part in (*halves, "Event")}
    types: dict = {}
    for part, body in halves.items():
        types.update(get_types_from_msg(body, placeholder[part]))
    event = (
        f"{_SERVICE_EVENT_INFO} info\n"
        f"{placeholder['Request']}[<=1] request\n"
        f"{placeholder['Response']}[<=1] response\n"
    )
    types.update(get_types_from_msg(event, placeholder["Event"]))
    renames = {old: f"{package}/srv/{name}_{part}" for part, old in placeholder.items()}
    return {renames.get(key, key): _rename_refs(value, renames) for key, value in types.items()}


def _rename_refs(typedef: tuple, renames: Mapping[str, str]) -> tuple:
    consts, fields = typedef
    return consts, [(field, _rename_field(desc, renames)) for field, desc in fields]


def _rename_field(desc: tuple, renames: Mapping[str, str]) -> tuple:
    kind, rest = desc
    if kind == Nodetype.NAME:
        return kind, renames.get(rest, rest)
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        inner, size = rest
        return kind, (_rename_field(inner, renames), size)
    return desc


def ensure_type(store: Typestore, msgtype: str, lookup: MsgLookup | None = None) -> None:
    """Make ``msgtype`` and every type it uses known to ``store``.

    Types missing from the store are asked from ``lookup`` (``.msg`` text), recursively.

    Raises:
        BagError: the type, or one it uses, is unknown and ``lookup`` does not find it.
    """
    pending = [msgtype]
    seen: set[str] = set()
    while pending:
        name = pending.pop()
        if name in seen:
            continue
        seen.add(name)
        if name not in store.fielddefs:
            text = lookup(name) if lookup is not None else None
            if text is None:
                msg = f"unknown message type {name!r}: no definition found"
                raise BagError(msg)
            try:
                store.register(get_types_from_msg(text, name))
            except TypesysError as err:
                msg = f"cannot parse the definition of {name!r}: {err}"
                raise BagError(msg) from err
        pending.extend(_referenced(store.fielddefs[name]))


def referenced_types(store: Typestore, msgtype: str) -> list[str]:
    """Every type ``msgtype`` uses, directly or through the types it uses, in the order
    found; names ``store`` does not know are listed but not followed."""
    found: list[str] = []
    pending = [msgtype]
    while pending:
        name = pending.pop()
        if name not in store.fielddefs:
            continue
        for used in _referenced(store.fielddefs[name]):
            if used not in found and used != msgtype:
                found.append(used)
                pending.append(used)
    return found


def _referenced(typedef: tuple) -> list[str]:
    names = []
    for _field, desc in typedef[1]:
        while desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            desc = desc[1][0]
        if desc[0] == Nodetype.NAME:
            names.append(desc[1])
    return names


def message_definition(store: Typestore, msgtype: str) -> tuple[str, str]:
    """``(definition text, RIHS01 hash)`` of ``msgtype`` as rosbag2 stores them."""
    try:
        text, _md5 = store.generate_msgdef(msgtype, ros_version=2)
        return text, store.hash_rihs01(msgtype)
    # rosbags asserts that nested types are package/msg/... (service types are not).
    except (TypesysError, AssertionError) as err:
        reason = str(err) or "rosbags writes definitions of msg types only"
        msg = f"cannot write a definition of message type {msgtype!r}: {reason}"
        raise BagError(msg) from err

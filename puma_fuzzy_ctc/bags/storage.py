"""
Storage access: which files of a bag to read, and with what (no rclpy).

`load` accepts a rosbag2 directory (``metadata.yaml`` plus MCAP or sqlite3 storage), a
directory holding only ``.mcap`` files (a recorder killed before it wrote
``metadata.yaml``), a bare ``.mcap`` file and a bare ``.db3`` file. Uncompressed MCAP
storage is read by `mcap_scan` (fast, tolerant of a truncated end); sqlite3 storage and
compressed bags are read with ``rosbags``' Reader.
"""

from pathlib import Path

from puma_fuzzy_ctc.bags.mcap_scan import MCAP_MAGIC, read_magic, scan_mcap_file
from puma_fuzzy_ctc.errors import BagError, yaml_problem

__all__ = ['Source', 'load', 'metadata']

_SQLITE_MAGIC = b'SQLite format 3\x00'


class Source:
    """Raw messages of the wanted topics plus the bag's topic inventory."""

    def __init__(self):
        self.types = {}      # topic -> msgtype
        self.counts = {}     # topic -> count
        self.messages = {}   # topic -> list of (log_time, raw)
        self.custom = {}     # custom_data
        self.warnings = []


def _read_rosbags(path, wanted, src):
    """Read with rosbags (complete bags); raises rosbags errors for the caller."""
    from rosbags.rosbag2 import Reader
    with Reader(path) as reader:
        for c in reader.connections:
            src.types.setdefault(c.topic, c.msgtype)
            src.counts[c.topic] = src.counts.get(c.topic, 0) + c.msgcount
        wanted_topics = wanted(src.types)
        conns = [c for c in reader.connections if c.topic in wanted_topics]
        for t in wanted_topics:
            src.messages.setdefault(t, [])
        # an empty list would mean every connection to rosbags
        for conn, ts, raw in reader.messages(connections=conns) if conns else ():
            src.messages[conn.topic].append((ts, raw))
        meta = getattr(getattr(reader, 'storage', None), 'metadata', None)
        custom = getattr(meta, 'custom', None)
        if custom:
            src.custom.update(custom)


def metadata(path):
    """Return the ``rosbag2_bagfile_information`` of a bag directory (or BagError)."""
    import yaml
    where = path / 'metadata.yaml'
    try:
        info = yaml.safe_load(where.read_text())
        return dict(info['rosbag2_bagfile_information'])
    except yaml.YAMLError as err:
        raise BagError(yaml_problem(str(where), err, f'rebuild it with ros2 bag reindex '
                                    f'{path}')) from None
    except (OSError, KeyError, TypeError) as err:
        raise BagError(f'{where} is not rosbag2 metadata: '
                       f'{str(err).splitlines()[0] if str(err) else type(err).__name__}'
                       ) from None


def load(path, wanted):
    """
    Read the messages of the topics ``wanted(types)`` selects from the bag at ``path``.

    Returns
    -------
    Source

    Raises
    ------
    BagError
        Missing path, not a bag, unreadable storage.

    """
    src = Source()
    if not path.exists():
        raise BagError(f'bag not found: {path}')
    if path.is_dir():
        mcaps = sorted(path.glob('*.mcap'))
        dbs = sorted(path.glob('*.db3'))
        if (path / 'metadata.yaml').is_file():
            meta = metadata(path)
            storage = meta.get('storage_identifier', '')
            plain = (meta.get('compression_mode') or 'none').lower() in ('', 'none')
            files = [path / Path(f).name for f in meta.get('relative_file_paths') or []]
            missing = [f.name for f in files if not f.exists()]
            if storage == 'mcap' and plain and not missing and files:
                for f in files:
                    scan_mcap_file(f, wanted, src)
                src.custom.update(meta.get('custom_data') or {})
                return src
            try:
                _read_rosbags(path, wanted, src)
                return src
            except Exception as err:  # noqa: BLE001 - rosbags raises many types
                if not mcaps:
                    raise BagError(f'cannot read bag {path}: {err}') from None
                src = Source()
                src.warnings.append(f'rosbags could not read {path.name} ({err}); '
                                    'reading its MCAP files directly')
        elif mcaps or dbs:
            src.warnings.append(f'{path} has no metadata.yaml (the recorder did not close '
                                'the bag); reading its storage files directly')
        else:
            raise BagError(f'{path} is not a rosbag2 bag: no metadata.yaml, .mcap or .db3 '
                           'file in it')
        for f in mcaps:
            scan_mcap_file(f, wanted, src)
        if not mcaps:
            for f in dbs:
                _read_db3(f, wanted, src)
        return src
    head = read_magic(path, 16)
    if not head:
        raise BagError(f'{path} is empty, not a bag')
    if head[:8] == MCAP_MAGIC or path.suffix == '.mcap':
        scan_mcap_file(path, wanted, src)
    elif head == _SQLITE_MAGIC:
        _read_db3(path, wanted, src)
    else:
        raise BagError(f'{path} is not a bag (neither a rosbag2 directory, an MCAP file '
                       'nor a sqlite3 file)')
    return src


def _read_db3(path, wanted, src):
    from rosbags.rosbag2 import ReaderError
    try:
        _read_rosbags(path, wanted, src)
    except (ReaderError, ValueError, KeyError) as err:
        raise BagError(f'cannot read sqlite3 bag file {path}: {err}') from None

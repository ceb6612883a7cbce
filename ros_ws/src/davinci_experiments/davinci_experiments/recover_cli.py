"""
Rebuild a readable rosbag2 bag after the recorder was killed (``davinci-bag-recover BAG``).

The equivalent of ``ros2 bag reindex`` for the bags of ``bag_writer.SegmentedBagWriter``
(and for any single-directory rosbag2 bag with MCAP or sqlite3 storage files):

1. every closed storage file ``BAG/*.mcap`` / ``BAG/*.db3`` is checked (opened with
   rosbags); a damaged one is salvaged like a truncated segment;
2. a segment left in its staging directory ``BAG/BAG_<i>/`` by a SIGKILL is moved into
   the bag if it is complete, otherwise salvaged: an MCAP file is read record by record
   up to the first truncated or corrupt record and every complete chunk's messages are
   rewritten into a complete file; an sqlite3 database is opened (SQLite rolls back the
   uncommitted transaction) and kept if it holds committed messages;
3. ``metadata.yaml`` (version 9) is rebuilt from the files, with the custom data of
   ``recording_info.json`` or of the previous ``metadata.yaml``.

Exit codes: 0 recovered, 2 not a bag directory or nothing readable.
"""

import argparse
import json
from pathlib import Path
import re
import shutil
import sqlite3
import struct
import sys

from davinci_experiments.bag_writer import bag_metadata, BAG_VERSION, FileRecord, INFO_FILE
from davinci_experiments.bag_writer import jazzy_typestore, STORAGE_PLUGINS, STORAGE_SUFFIXES
from davinci_experiments.bag_writer import TopicRecord, write_metadata
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.errors import ReaderError
from rosbags.rosbag2.metadata import parse_qos
from rosbags.rosbag2.storage_mcap import McapReader
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader
from rosbags.typesys import get_typestore, Stores
from rosbags.typesys.msg import get_types_from_msg
import yaml

EXIT_OK = 0
EXIT_FAILED = 2
_READERS = {'.mcap': McapReader, '.db3': Sqlite3Reader}
_STORAGE_OF_SUFFIX = {v: k for k, v in STORAGE_SUFFIXES.items()}


class RecoverError(RuntimeError):
    """A bag that cannot be recovered (message names the bag and the reason)."""


def _natural_key(path):
    return [int(p) if p.isdigit() else p for p in re.split(r'(\d+)', path.name)]


def _scan_file(path):
    """Return (FileRecord, {topic key: (TopicRecord, count)}) of a complete storage file."""
    reader = _READERS[path.suffix](path)
    reader.open()
    try:
        topics = {}
        for conn in reader.connections:
            key = (conn.topic, conn.msgtype, tuple(conn.ext.offered_qos_profiles))
            record, count = topics.get(key, (TopicRecord(conn.topic, conn.msgtype,
                                                         key[2], conn.digest), 0))
            topics[key] = (record, count + conn.msgcount)
        meta = reader.metadata
        count = meta.message_count
        start = meta.start_time if count else 0
        duration = (meta.end_time - 1 - meta.start_time) if count else 0
        return FileRecord(path.name, start, duration, count), topics
    finally:
        reader.close()


def _readable(path):
    try:
        _scan_file(path)
    except (ReaderError, OSError, ValueError, KeyError, IndexError):
        return False
    return True


def salvage_mcap(source, target):
    """
    Rewrite the readable messages of a (truncated) MCAP ``source`` into ``target``.

    ``target`` is the storage file path ``DIR/NAME.mcap`` to create; returns the number
    of messages salvaged (0: nothing written).
    """
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas, channels, messages = {}, {}, []
    with open(source, 'rb') as stream:
        try:
            for record in StreamReader(stream, validate_crcs=True).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    messages.append(record)
        except (McapError, EOFError, struct.error, ValueError, KeyError, IndexError,
                OSError, UnicodeDecodeError):
            pass  # truncated or corrupt from here on: keep what was complete
    messages = [m for m in messages if m.channel_id in channels
                and channels[m.channel_id].schema_id in schemas]
    if not messages:
        return 0
    staging = target.parent / (target.stem + '.salvage')
    if staging.exists():
        shutil.rmtree(staging)
    store = jazzy_typestore()
    writer = Writer(staging / target.stem, version=BAG_VERSION,
                    storage_plugin=STORAGE_PLUGINS['mcap'])
    staging.mkdir()
    writer.open()
    conns = {}
    for cid, channel in sorted(channels.items()):
        schema = schemas.get(channel.schema_id)
        if schema is None:
            continue
        msgdef = schema.data.decode()
        digest = _type_hash(store, schema.name, msgdef)
        qos = parse_qos(channel.metadata.get('offered_qos_profiles', ''))
        conns[cid] = writer.add_connection(channel.topic, schema.name, msgdef=msgdef,
                                           rihs01=digest, serialization_format='cdr',
                                           offered_qos_profiles=qos)
    for message in messages:
        writer.write(conns[message.channel_id], message.log_time, message.data)
    writer.close()
    (staging / target.stem / target.name).replace(target)
    shutil.rmtree(staging)
    return len(messages)


def _type_hash(store, msgtype, msgdef):
    if msgtype in store.fielddefs:
        return store.hash_rihs01(msgtype)
    local = get_typestore(Stores.EMPTY)
    local.register(get_types_from_msg(msgdef, msgtype))
    return local.hash_rihs01(msgtype)


def salvage_sqlite3(source, target):
    """
    Keep an sqlite3 segment if its committed state holds messages; return their number.

    Opening it read-write lets SQLite roll back the transaction the kill interrupted.
    """
    try:
        conn = sqlite3.connect(source)
        try:
            count = conn.execute('SELECT count(*) FROM messages').fetchone()[0]
            topics = conn.execute('SELECT count(*) FROM topics').fetchone()[0]
        finally:
            conn.close()
    except sqlite3.DatabaseError:
        return 0
    if not count or not topics:
        return 0
    journal = Path(str(source) + '-journal')
    if journal.exists():
        journal.unlink()
    Path(source).replace(target)
    return count


def _old_custom_data(bag):
    info = bag / INFO_FILE
    if info.exists():
        try:
            data = json.loads(info.read_text())
            return data.get('custom_data') or {}, data.get('storage')
        except (json.JSONDecodeError, OSError):
            pass
    meta = bag / 'metadata.yaml'
    if meta.exists():
        try:
            data = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
            return data.get('custom_data') or {}, data.get('storage_identifier')
        except (yaml.YAMLError, KeyError, TypeError, OSError):
            pass
    return {}, None


def recover_bag(bag, log=print):
    """
    Rebuild ``bag``/metadata.yaml from its storage files; return the metadata dict.

    Raises RecoverError when ``bag`` is not a directory or holds no readable file.
    """
    bag = Path(bag)
    if not bag.is_dir():
        raise RecoverError(f'{bag}: not a bag directory')
    custom, storage = _old_custom_data(bag)
    suffixes = [STORAGE_SUFFIXES[storage]] if storage in STORAGE_SUFFIXES \
        else list(STORAGE_SUFFIXES.values())

    # 1. staged segments (the one a SIGKILL interrupted), then closed files.
    for staged_dir in sorted((d for d in bag.iterdir() if d.is_dir()), key=_natural_key):
        for suffix in suffixes:
            staged = staged_dir / (staged_dir.name + suffix)
            if not staged.exists():
                continue
            target = bag / staged.name
            if target.exists():
                log(f'{staged}: {target.name} exists already; leaving the staged copy')
                continue
            if suffix == '.mcap' and _readable(staged):
                staged.replace(target)
                log(f'{target.name}: complete segment moved into the bag')
            elif suffix == '.mcap':
                n = salvage_mcap(staged, target)
                log(f'{target.name}: salvaged {n} messages from a truncated segment')
            else:  # opened read-write so that SQLite rolls back a hot journal first
                n = salvage_sqlite3(staged, target)
                log(f'{target.name}: {n} committed messages'
                    + ('' if n else ' (uncommitted segment dropped)'))
            shutil.rmtree(staged_dir)
    files = sorted((f for f in bag.iterdir() if f.is_file() and f.suffix in suffixes),
                   key=_natural_key)
    records, topics = [], {}
    for path in files:
        if not _readable(path):
            damaged = path.with_name(path.name + '.damaged')
            path.replace(damaged)
            n = salvage_mcap(damaged, path) if path.suffix == '.mcap' \
                else salvage_sqlite3(damaged, path)
            log(f'{path.name}: damaged, salvaged {n} messages (original kept as '
                f'{damaged.name})')
            if not n:
                continue
        record, file_topics = _scan_file(path)
        records.append(record)
        for key, (topic, count) in file_topics.items():
            if key not in topics:
                topics[key] = topic
            topics[key].count += count
    if not records:
        raise RecoverError(f'{bag}: no readable storage file ({", ".join(suffixes)})')
    storage_ids = {_STORAGE_OF_SUFFIX[Path(r.path).suffix] for r in records}
    if len(storage_ids) > 1:
        raise RecoverError(f'{bag}: mixes storage formats {sorted(storage_ids)}')
    metadata = bag_metadata(storage_ids.pop(), records, list(topics.values()), custom)
    write_metadata(bag, metadata)
    info = metadata['rosbag2_bagfile_information']
    log(f'{bag}: metadata.yaml rebuilt: {len(records)} files, {info["message_count"]} '
        'messages')
    return metadata


def main(argv=None):
    """Run ``davinci-bag-recover BAG [BAG...]``; return the exit code."""
    parser = argparse.ArgumentParser(
        prog='davinci-bag-recover',
        description='Rebuild metadata.yaml of a rosbag2 bag whose recorder was killed.')
    parser.add_argument('bags', nargs='+', metavar='BAG', help='bag directory')
    args = parser.parse_args(argv)
    code = EXIT_OK
    for bag in args.bags:
        try:
            recover_bag(bag)
        except RecoverError as err:
            print(f'davinci-bag-recover: {err}', file=sys.stderr)
            code = EXIT_FAILED
    return code


if __name__ == '__main__':
    sys.exit(main())

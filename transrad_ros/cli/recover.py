"""transrad-recover: rewrite a killed recording whole, from its complete chunks.

``transrad-recover BAG_DIR`` (or the .mcap itself) reads every message of the file's complete
chunks, as ``mcap recover`` and ``ros2 bag reindex`` do, writes them into a new file of the
same name with its summary, indexes, footer and rosbag2 metadata record, and rewrites
``metadata.yaml``; the file as the kill left it is kept beside it as ``NAME.mcap.truncated``.
Standard tools (rosbags, ``pymcap-cli doctor``, ``ros2 bag info``) then read the bag. A file
that is whole is left as it is. Exit 2 with one line for what cannot be recovered.
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path
import struct
import sys

from mcap.exceptions import InvalidMagic, McapError
from mcap.stream_reader import StreamReader
from mcap.records import Channel, Footer, Message, Schema
import yaml

from ..io.mcap_replay import missing
from ..io.mcap_sink import McapRecorder


def _records(path: Path):
    """Return (schemas, channels, messages, cut) of a file: what its complete chunks hold."""
    schemas, channels, messages, cut = {}, {}, [], None
    with open(path, 'rb') as stream:
        try:
            for record in StreamReader(stream, skip_magic=False, emit_chunks=False,
                                       validate_crcs=True).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    messages.append(record)
                elif isinstance(record, Footer):
                    return schemas, channels, messages, None
        except InvalidMagic:
            raise ValueError(f'{path}: not an MCAP file') from None
        except (McapError, ValueError, struct.error, EOFError) as error:
            cut = error
    return schemas, channels, messages, cut or EOFError('no footer')


def recover(target: str | os.PathLike) -> str:
    """Rewrite the bag at ``target`` (a folder or its .mcap); return what was done."""
    target = Path(target)
    files = sorted(target.glob('*.mcap')) if target.is_dir() else [target]
    if len(files) != 1:
        raise ValueError(f'{target}: expected one .mcap file, found {len(files)}')
    path = files[0]
    schemas, channels, messages, cut = _records(path)
    if cut is None:
        return f'{path}: whole, left as it is ({len(messages)} messages)'
    if not messages:
        raise ValueError(f'{path}: nothing to recover: {missing(cut)}, before any complete chunk')
    kept = path.with_name(path.name + '.truncated')
    os.replace(path, kept)
    recorder = McapRecorder(path)
    for channel in channels.values():
        offers = yaml.safe_load(channel.metadata.get('offered_qos_profiles', '') or '[]')
        recorder.add_topic(channel.topic, schemas[channel.schema_id].name,
                           offer=offers[0] if offers else None)
    for message in sorted(messages, key=lambda m: m.log_time):
        recorder.write(channels[message.channel_id].topic, message.data, message.log_time,
                       message.publish_time)
    recorder.close()
    return (f'{path}: {len(messages)} messages of its complete chunks written with a summary, '
            f'indexes, footer and metadata.yaml ({missing(cut)}); as killed: {kept.name}')


def main(argv=None) -> int:
    """Recover each bag named on the command line; exit 2 on the first that cannot be."""
    ap = argparse.ArgumentParser(prog='transrad-recover', description=__doc__.split('\n')[0])
    ap.add_argument('bags', nargs='+', metavar='BAG_DIR', help='a bag folder or its .mcap')
    args = ap.parse_args(argv)
    for bag in args.bags:
        try:
            print(recover(bag))
        except (OSError, ValueError, KeyError) as error:
            print(f'transrad-recover: {error}', file=sys.stderr)
            return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())

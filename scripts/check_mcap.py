#!/usr/bin/env python3
"""Independent checker of arbornav MCAP recordings, built on the official MCAP Python reader.

Usage (through the wrapper, which provides the pinned virtual environment):

    bash scripts/check-mcap.sh FILE.mcap [--expect-json EXPECT.json] [--allow-truncated] [--json-out OUT.json]

What it checks, independently of the Rust code that wrote the file:
  * a sequential pass over every record (chunk CRCs validated): every schema, channel and message;
  * every message decodes with its schema: protobuf through mcap-protobuf-support's decoder factory,
    JSON through json.loads plus the top-level `required` keys (and their JSON types) of its jsonschema;
  * log times never decrease within a channel; quaternions of poses and transforms are unit length;
  * for a complete file: the summary's statistics agree with the counted messages, and a second pass with
    the official indexed reader (`make_reader(...).iter_decoded_messages`) sees the same counts;
  * with --expect-json: per-topic message counts (exactly, no topic missing or extra), and optionally
    metadata key/values, attachment names, whether the file is truncated, and minimum message rates of
    topics over time windows (a physics executor's motion: /scene at 30 Hz or more during a primitive).

EXPECT.json:
    {"topics": {"/llm": 3, "/scene": 7},
     "metadata": {"arbornav": {"scenario": "S1"}},      # optional, subset of each record
     "attachments": ["S1.toml"],                           # optional, exact list of names
     "truncated": false,                                   # optional
     "rates": [{"topic": "/scene", "from_s": 0.1, "to_s": 2.6, "min_hz": 30}]}   # optional
    A rate holds when the topic has messages within [from_s, to_s] at most 1/min_hz apart, the first at
    most 1/min_hz after from_s and the last at most 1/min_hz before to_s (log times, distinct times
    counted once).

Exit status: 0 when every check passed, 1 when any failed, 2 on a usage error.
"""

import argparse
import json
import math
import sys
from collections import OrderedDict

try:
    from mcap.decoder import DecoderFactory as McapDecoderFactory
    from mcap.reader import make_reader
    from mcap.records import Attachment, Channel, Footer, Header, Message, Metadata, Schema, Statistics
    from mcap.stream_reader import StreamReader
    from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
except ImportError as e:  # pragma: no cover - environment problem, reported plainly
    print(f"check_mcap: the mcap packages are missing ({e}); run: bash scripts/check-mcap.sh --setup", file=sys.stderr)
    sys.exit(2)

JSON_TYPES = {
    "object": dict,
    "array": list,
    "string": str,
    "boolean": bool,
    "null": type(None),
}


def json_type_ok(value, declared):
    """Whether `value` has one of the JSON Schema types in `declared` (a name or a list of names)."""
    names = declared if isinstance(declared, list) else [declared]
    for name in names:
        if name == "number" and isinstance(value, (int, float)) and not isinstance(value, bool):
            return True
        if name == "integer" and isinstance(value, int) and not isinstance(value, bool):
            return True
        py = JSON_TYPES.get(name)
        if py is not None and isinstance(value, py) and not (py is not bool and isinstance(value, bool)):
            return True
    return False


class JsonDecoderFactory(McapDecoderFactory):
    """Decodes `json` messages for the official reader's iter_decoded_messages."""

    def decoder_for(self, message_encoding, schema):
        if message_encoding != "json":
            return None
        return lambda data: json.loads(data)


class Checker:
    def __init__(self, path):
        self.path = path
        self.failures = []
        self.schemas = {}  # id -> Schema
        self.channels = {}  # id -> Channel
        self.json_schemas = {}  # schema id -> parsed jsonschema
        self.counts = OrderedDict()  # topic -> count
        self.last_time = {}  # channel id -> last log time
        self.times = {}  # topic -> log times in file order
        self.rates = []  # measured rates of the expectation's windows
        self.metadata = []  # (name, dict)
        self.attachments = []  # names
        self.statistics = None
        self.header = None
        self.complete = False
        self.truncated_reason = None
        self.protobuf = ProtobufDecoderFactory()
        self.decoders = {}  # channel id -> callable

    def fail(self, message):
        self.failures.append(message)

    # --- pass 1: every record, in file order -------------------------------------------------------
    def sequential_pass(self):
        with open(self.path, "rb") as f:
            reader = StreamReader(f, validate_crcs=True)
            try:
                for record in reader.records:
                    self.on_record(record)
            except Exception as e:  # a cut file ends in a broken or missing record
                self.truncated_reason = f"{type(e).__name__}: {e}"
        if self.header is None:
            self.fail(f"no MCAP header ({self.truncated_reason})")

    def on_record(self, record):
        if isinstance(record, Header):
            self.header = record
        elif isinstance(record, Schema):
            self.schemas[record.id] = record
            if record.encoding == "jsonschema":
                try:
                    self.json_schemas[record.id] = json.loads(record.data)
                except ValueError as e:
                    self.fail(f"schema {record.name}: jsonschema is not JSON ({e})")
        elif isinstance(record, Channel):
            if record.schema_id != 0 and record.schema_id not in self.schemas:
                self.fail(f"channel {record.topic} names unknown schema {record.schema_id}")
            self.channels[record.id] = record
        elif isinstance(record, Message):
            self.on_message(record)
        elif isinstance(record, Metadata):
            self.metadata.append((record.name, dict(record.metadata)))
        elif isinstance(record, Attachment):
            self.attachments.append(record.name)
        elif isinstance(record, Statistics):
            self.statistics = record
        elif isinstance(record, Footer):
            self.complete = True

    def on_message(self, msg):
        channel = self.channels.get(msg.channel_id)
        if channel is None:
            self.fail(f"message on unknown channel {msg.channel_id}")
            return
        topic = channel.topic
        self.counts[topic] = self.counts.get(topic, 0) + 1
        where = f"{topic} message {self.counts[topic]}"
        last = self.last_time.get(msg.channel_id)
        if last is not None and msg.log_time < last:
            self.fail(f"{where}: log time {msg.log_time} goes back (previous {last})")
        self.last_time[msg.channel_id] = msg.log_time
        self.times.setdefault(topic, []).append(msg.log_time)
        schema = self.schemas.get(channel.schema_id)
        if channel.message_encoding == "json":
            self.check_json(where, msg.data, schema)
        elif channel.message_encoding == "protobuf":
            self.check_protobuf(where, msg, channel, schema)
        else:
            self.fail(f"{where}: unexpected message encoding {channel.message_encoding!r}")

    def check_json(self, where, data, schema):
        try:
            value = json.loads(data)
        except ValueError as e:
            self.fail(f"{where}: not JSON ({e})")
            return
        if schema is None or schema.encoding != "jsonschema":
            self.fail(f"{where}: JSON channel without a jsonschema")
            return
        js = self.json_schemas.get(schema.id)
        if js is None:
            return  # already reported
        if js.get("type") == "object" and not isinstance(value, dict):
            self.fail(f"{where}: schema {schema.name} wants an object")
            return
        props = js.get("properties", {})
        for key in js.get("required", []):
            if key not in value:
                self.fail(f"{where}: required key {key!r} of {schema.name} is missing")
                continue
            declared = props.get(key, {}).get("type")
            if declared is not None and not json_type_ok(value[key], declared):
                self.fail(f"{where}: key {key!r} is {type(value[key]).__name__}, schema says {declared}")

    def check_protobuf(self, where, msg, channel, schema):
        if schema is None or schema.encoding != "protobuf":
            self.fail(f"{where}: protobuf channel without a protobuf schema")
            return
        decoder = self.decoders.get(channel.id)
        if decoder is None:
            try:
                decoder = self.protobuf.decoder_for(channel.message_encoding, schema)
            except Exception as e:
                self.fail(f"{where}: schema {schema.name} does not load: {e}")
                return
            if decoder is None:
                self.fail(f"{where}: no protobuf decoder for {schema.name}")
                return
            self.decoders[channel.id] = decoder
        try:
            decoded = decoder(msg.data)
        except Exception as e:
            self.fail(f"{where}: does not decode as {schema.name}: {e}")
            return
        self.check_semantics(where, schema.name, decoded)

    def check_semantics(self, where, name, m):
        def unit(q, what):
            n = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
            if abs(n - 1.0) > 1e-6:
                self.fail(f"{where}: {what} quaternion has norm {n:.6f}")

        if name == "foxglove.SceneUpdate":
            for e in m.entities:
                if not e.id or not e.frame_id:
                    self.fail(f"{where}: scene entity without id or frame_id")
                for cube in e.cubes:
                    unit(cube.pose.orientation, f"entity {e.id} cube")
        elif name == "foxglove.FrameTransforms":
            for t in m.transforms:
                if not t.parent_frame_id or not t.child_frame_id:
                    self.fail(f"{where}: transform without frame ids")
                unit(t.rotation, "transform")
        elif name == "foxglove.PoseInFrame":
            if not m.frame_id:
                self.fail(f"{where}: pose without frame_id")
            unit(m.pose.orientation, "pose")
        elif name == "foxglove.Log":
            if not m.message:
                self.fail(f"{where}: empty log message")

    # --- pass 2: the official indexed reader --------------------------------------------------------
    def indexed_pass(self):
        counts = {}
        with open(self.path, "rb") as f:
            reader = make_reader(f, decoder_factories=[ProtobufDecoderFactory(), JsonDecoderFactory()])
            summary = reader.get_summary()
            if summary is None:
                self.fail("complete file without a summary section")
                return
            for _schema, channel, _message, _decoded in reader.iter_decoded_messages(log_time_order=False):
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
            metadata_names = sorted(m.name for m in reader.iter_metadata())
            attachment_names = sorted(a.name for a in reader.iter_attachments())
        if counts != dict(self.counts):
            self.fail(f"indexed reader counts {counts} differ from the sequential pass {dict(self.counts)}")
        if metadata_names != sorted(n for n, _ in self.metadata):
            self.fail(f"indexed metadata {metadata_names} differ from the sequential pass")
        if attachment_names != sorted(self.attachments):
            self.fail(f"indexed attachments {attachment_names} differ from the sequential pass")
        if self.statistics is not None:
            by_topic = {}
            for cid, n in self.statistics.channel_message_counts.items():
                ch = self.channels.get(cid)
                if ch is not None and n:
                    by_topic[ch.topic] = by_topic.get(ch.topic, 0) + n
            if by_topic != dict(self.counts):
                self.fail(f"statistics say {by_topic}, messages counted {dict(self.counts)}")
        else:
            self.fail("complete file without a statistics record")

    # --- expectations -------------------------------------------------------------------------------
    def compare(self, expect):
        topics = expect.get("topics")
        if topics is not None:
            for topic in sorted(set(topics) | set(self.counts)):
                want, got = topics.get(topic, 0), self.counts.get(topic, 0)
                if want != got:
                    self.fail(f"topic {topic}: expected {want} message(s), found {got}")
        for name, wanted in expect.get("metadata", {}).items():
            records = [m for n, m in self.metadata if n == name]
            if not records:
                self.fail(f"metadata record {name!r} is missing")
                continue
            for key, value in wanted.items():
                if records[0].get(key) != value:
                    self.fail(f"metadata {name}.{key} = {records[0].get(key)!r}, expected {value!r}")
        if "attachments" in expect and sorted(expect["attachments"]) != sorted(self.attachments):
            self.fail(f"attachments {sorted(self.attachments)}, expected {sorted(expect['attachments'])}")
        for rate in expect.get("rates", []):
            self.check_rate(rate)
        if "truncated" in expect and bool(expect["truncated"]) != (not self.complete):
            self.fail(f"truncated = {not self.complete}, expected {bool(expect['truncated'])}")

    def check_rate(self, rate):
        try:
            topic = rate["topic"]
            lo, hi = round(float(rate["from_s"]) * 1e9), round(float(rate["to_s"]) * 1e9)
            min_hz = float(rate["min_hz"])
        except (KeyError, TypeError, ValueError) as e:
            self.fail(f"rate expectation {rate!r} is malformed ({e})")
            return
        times = sorted(set(t for t in self.times.get(topic, []) if lo <= t <= hi))
        where = f"rate of {topic} over {lo / 1e9:.3f}-{hi / 1e9:.3f} s"
        if len(times) < 2 or hi <= lo or min_hz <= 0:
            self.fail(f"{where}: {len(times)} message time(s), need at least 2")
            return
        gaps = [b - a for a, b in zip(times, times[1:])]
        gaps += [times[0] - lo, hi - times[-1]]
        max_gap_s = max(gaps) / 1e9
        mean_hz = (len(times) - 1) / ((times[-1] - times[0]) / 1e9)
        self.rates.append({"topic": topic, "from_s": lo / 1e9, "to_s": hi / 1e9, "messages": len(times),
                           "max_gap_s": max_gap_s, "mean_hz": mean_hz})
        # one nanosecond of rounding allowed
        if max(gaps) > 1e9 / min_hz + 1:
            self.fail(f"{where}: largest gap {max_gap_s:.4f} s is more than 1/{min_hz:g} Hz "
                      f"({len(times)} message times, mean {mean_hz:.1f} Hz)")

    def report(self):
        return {
            "file": self.path,
            "complete": self.complete,
            "truncated": not self.complete,
            "truncated_reason": self.truncated_reason,
            "library": self.header.library if self.header else None,
            "topics": dict(self.counts),
            "schemas": {
                ch.topic: self.schemas[ch.schema_id].name if ch.schema_id in self.schemas else None
                for ch in self.channels.values()
            },
            "metadata": {name: m for name, m in self.metadata},
            "attachments": self.attachments,
            "rates": self.rates,
            "failures": self.failures,
        }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("file", help="the .mcap recording")
    ap.add_argument("--expect-json", help="expected per-topic counts etc. (see above)")
    ap.add_argument("--allow-truncated", action="store_true", help="accept a file without footer")
    ap.add_argument("--json-out", help="write what was read as JSON to this file")
    ap.add_argument("--quiet", action="store_true", help="print only failures and the verdict")
    args = ap.parse_args(argv)

    expect = None
    if args.expect_json:
        try:
            with open(args.expect_json, encoding="utf-8") as f:
                expect = json.load(f)
        except (OSError, ValueError) as e:
            print(f"check_mcap: cannot read {args.expect_json}: {e}", file=sys.stderr)
            return 2
    try:
        open(args.file, "rb").close()
    except OSError as e:
        print(f"check_mcap: cannot open {args.file}: {e}", file=sys.stderr)
        return 2

    c = Checker(args.file)
    c.sequential_pass()
    allow_truncated = args.allow_truncated or bool(expect and expect.get("truncated"))
    if c.complete:
        if c.truncated_reason:
            c.fail(f"error after the footer: {c.truncated_reason}")
        c.indexed_pass()
    elif not allow_truncated:
        c.fail(f"file is truncated (no footer): {c.truncated_reason}")
    if expect is not None:
        c.compare(expect)

    rep = c.report()
    if not args.quiet:
        print(f"{args.file}: {'complete' if c.complete else 'TRUNCATED'}, written by {rep['library']}")
        for topic, n in sorted(c.counts.items()):
            print(f"  {topic:<16} {n:>6}  {rep['schemas'].get(topic)}")
        for name, m in c.metadata:
            print(f"  metadata {name}: " + ", ".join(f"{k}={v}" for k, v in sorted(m.items())))
        for name in c.attachments:
            print(f"  attachment {name}")
    if args.json_out:
        with open(args.json_out, "w", encoding="utf-8") as f:
            json.dump(rep, f, indent=2, sort_keys=True)
    for failure in c.failures:
        print(f"FAIL: {failure}")
    total = sum(c.counts.values())
    if c.failures:
        print(f"check_mcap: {len(c.failures)} failure(s) in {total} message(s)")
        return 1
    print(f"check_mcap: OK, {total} message(s) on {len(c.counts)} topic(s) decoded")
    return 0


if __name__ == "__main__":
    sys.exit(main())

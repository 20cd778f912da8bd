"""Check a flexhil recording with the official Python mcap reader, independently of the Rust
code: a ROS 2 CDR channel (message encoding `cdr`, schema `ros2msg`) is decoded by the
mcap-ros2-support decoder from its own schema, a JSON channel parses as JSON and is valid
against its JSON Schema. Prints one JSON object: counts per topic, schema names and encodings
per topic, metadata records, attachments, the number of invalid messages with the first few
reasons, the first log time (ns), and with `--dump TOPIC` (repeatable) every message of
TOPIC as decoded (a CDR bounded sequence as a list; NaN and ±infinity as the strings "NaN",
"Infinity", "-Infinity").

Usage: check_recording.py RUN.mcap [--dump TOPIC]...

Needs the PyPI packages mcap, mcap-ros2-support and jsonschema (scripts/py-venv installs
them)."""
import json
import math
import sys

import jsonschema
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def plain(v):
    """A decoded value as JSON can hold it."""
    if hasattr(v, "__slots__"):
        return {k: plain(getattr(v, k)) for k in v.__slots__}
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return "NaN" if math.isnan(v) else ("Infinity" if v > 0 else "-Infinity")
    return v


def main(path, dump):
    counts, schemas, invalid, reasons, validators = {}, {}, 0, [], {}
    dumped = {t: [] for t in dump}
    first_log_time = None
    cdr = DecoderFactory()
    decoders = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            topic = channel.topic
            if topic not in schemas:
                schemas[topic] = {"name": schema.name, "encoding": schema.encoding,
                                  "message_encoding": channel.message_encoding}
                if channel.message_encoding == "cdr":
                    decoders[topic] = cdr.decoder_for(channel.message_encoding, schema)
                else:
                    s = json.loads(schema.data)
                    cls = jsonschema.validators.validator_for(s)
                    cls.check_schema(s)
                    validators[topic] = cls(s)
            counts[topic] = counts.get(topic, 0) + 1
            if first_log_time is None:
                first_log_time = message.log_time
            try:
                if topic in decoders:
                    value = plain(decoders[topic](message.data))
                else:
                    value = json.loads(message.data)
                    errors = list(validators[topic].iter_errors(value))
                    if errors:
                        raise ValueError(errors[0].message)
            except Exception as e:  # noqa: BLE001 (any failure to decode is the finding)
                invalid += 1
                if len(reasons) < 5:
                    reasons.append(f"{topic}: {e}")
                continue
            if topic in dumped:
                dumped[topic].append(value)
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = [a.name for a in reader.iter_attachments()]
    print(json.dumps({"counts": counts, "schemas": schemas, "metadata": metadata,
                      "attachments": attachments, "invalid": invalid, "reasons": reasons,
                      "first_log_time_ns": first_log_time, "messages": dumped}))


if __name__ == "__main__":
    args = sys.argv[1:]
    dump = [args[i + 1] for i, a in enumerate(args) if a == "--dump" and i + 1 < len(args)]
    main(args[0], dump)

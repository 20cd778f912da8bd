"""Check a flexhil recording with the official Python mcap reader, independently of the Rust
code: every message parses as JSON and is valid against its channel's JSON Schema. Prints one
JSON object: counts per topic, schema names per topic, metadata records, attachments, the
number of invalid messages with the first few reasons, and the first log time (ns).

Needs the PyPI packages mcap and jsonschema (scripts/test installs them)."""
import json
import sys

import jsonschema
from mcap.reader import make_reader


def main(path):
    counts, schemas, invalid, reasons, validators = {}, {}, 0, [], {}
    first_log_time = None
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            topic = channel.topic
            if topic not in validators:
                s = json.loads(schema.data)
                cls = jsonschema.validators.validator_for(s)
                cls.check_schema(s)
                validators[topic] = cls(s)
                schemas[topic] = {"name": schema.name, "encoding": schema.encoding,
                                  "message_encoding": channel.message_encoding}
            counts[topic] = counts.get(topic, 0) + 1
            if first_log_time is None:
                first_log_time = message.log_time
            errors = list(validators[topic].iter_errors(json.loads(message.data)))
            if errors:
                invalid += 1
                if len(reasons) < 5:
                    reasons.append(f"{topic}: {errors[0].message}")
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = [a.name for a in reader.iter_attachments()]
    print(json.dumps({"counts": counts, "schemas": schemas, "metadata": metadata,
                      "attachments": attachments, "invalid": invalid, "reasons": reasons,
                      "first_log_time_ns": first_log_time}))


if __name__ == "__main__":
    main(sys.argv[1])

"""Opens a deburr MCAP recording with the `mcap` package, as a colleague's tools would, and
checks it the way they would rely on it: every channel's schema is a valid JSON schema
(encoding `jsonschema`) and every message on it validates against it; the summary's
statistics and channel counts agree with the messages read; the chunk CRCs hold. Prints one
JSON object for tests/stream/recording.rs to compare with the run: the count per topic, the
joint names and positions of /joint_states, the commanded DH angles of /deburr/tick, the
sequence numbers of /deburr/setpoint and the child frames of /tf.

Usage: python3 check_recording.py RUN.mcap   (exit 1 with the reason on any failure)
"""

import json
import sys

import jsonschema
from mcap.reader import make_reader


def main(path):
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        if summary is None:
            sys.exit(f"{path}: no summary section")
        header = reader.get_header()
        validators = {}
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            if schema.encoding != "jsonschema" or channel.message_encoding != "json":
                sys.exit(f"{channel.topic}: schema encoding {schema.encoding}, message encoding {channel.message_encoding}")
            document = json.loads(schema.data)
            if document.get("title") != schema.name:
                sys.exit(f"{channel.topic}: schema {schema.name} titled {document.get('title')}")
            jsonschema.Draft202012Validator.check_schema(document)
            validators[channel.id] = (schema.name, jsonschema.Draft202012Validator(document))
        counts = {}
        out = {"library": header.library, "schemas": {}, "joint_names": None,
               "joint_positions": [], "tick_commanded": [], "ticks": 0,
               "setpoint_seqs": [], "tf_children": None, "report_finished": None,
               "metadata": {}}
        for _schema, channel, message in reader.iter_messages(log_time_order=False):
            name, validator = validators[channel.id]
            data = json.loads(message.data)
            errors = sorted(validator.iter_errors(data), key=str)
            if errors:
                sys.exit(f"{channel.topic} message {counts.get(channel.topic, 0)}: {errors[0].message}")
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            out["schemas"][channel.topic] = name
            if channel.topic == "/joint_states":
                names = [j["name"] for j in data["joints"]]
                if out["joint_names"] is None:
                    out["joint_names"] = names
                elif names != out["joint_names"]:
                    sys.exit(f"/joint_states: names changed to {names}")
                out["joint_positions"].append([j["position"] for j in data["joints"]])
            elif channel.topic == "/deburr/tick":
                out["ticks"] += 1
                if data.get("commanded_rad") is not None:
                    out["tick_commanded"].append(data["commanded_rad"])
            elif channel.topic == "/deburr/setpoint":
                out["setpoint_seqs"].append(data["seq"])
            elif channel.topic == "/tf" and out["tf_children"] is None:
                out["tf_children"] = [t["child_frame_id"] for t in data["transforms"]]
            elif channel.topic == "/deburr/report":
                out["report_finished"] = data.get("finished")
        for record in reader.iter_metadata():
            if record.name == "deburr":
                out["metadata"] = dict(record.metadata)
        stats = summary.statistics
        if stats is None:
            sys.exit(f"{path}: no statistics record")
        if stats.message_count != sum(counts.values()):
            sys.exit(f"statistics say {stats.message_count} messages, {sum(counts.values())} read")
        for channel_id, n in stats.channel_message_counts.items():
            topic = summary.channels[channel_id].topic
            if counts.get(topic, 0) != n:
                sys.exit(f"{topic}: statistics say {n} messages, {counts.get(topic, 0)} read")
        out["counts"] = counts
        print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1])

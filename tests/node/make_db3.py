"""Writes the rosbag2 SQLite fixtures of tests/test_ros2.cpp from CDR payloads serialized by
Foxglove's writer (make_fixtures.mjs passes them as JSON: topic -> type, definition, [log time
ns, hex]):
  humble_db3/   metadata.yaml + humble_db3_0.db3, tables topics and messages only (Humble: no
                definition carried)
  jazzy.db3     one file, schema version 4: schema, metadata, topics (type_description_hash),
                message_definitions (ros2msg text), messages
  split_db3/    metadata.yaml + two files, the messages split at the middle of the log time
With --seeds: the fuzz_db3 seeds instead, seed_humble.db3 and seed_jazzy.db3 (single files).
usage: /usr/bin/python3 make_db3.py PAYLOAD.json OUT_DIR [--seeds]"""
import json
import os
import shutil
import sqlite3
import sys

payload = json.load(open(sys.argv[1]))
out = sys.argv[2]


def db(path, topics, rows, jazzy):
    if os.path.exists(path):
        os.remove(path)
    con = sqlite3.connect(path)
    if jazzy:
        con.executescript("""
            CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
            CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);
            CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
              serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL, type_description_hash TEXT NOT NULL);
            CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL, encoding TEXT NOT NULL,
              encoded_message_definition TEXT NOT NULL, type_description_hash TEXT NOT NULL);
            CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, data BLOB NOT NULL);
            CREATE INDEX timestamp_idx ON messages (timestamp ASC);
            INSERT INTO schema VALUES (4, 'jazzy');""")
        for i, (name, t) in enumerate(topics, 1):
            con.execute("INSERT INTO topics VALUES (?, ?, ?, 'cdr', '', '')", (i, name, t["type"]))
            con.execute("INSERT INTO message_definitions VALUES (?, ?, 'ros2msg', ?, '')",
                        (i, t["type"], t["definition"]))
    else:
        con.executescript("""
            CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
              serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
            CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, data BLOB NOT NULL);
            CREATE INDEX timestamp_idx ON messages (timestamp ASC);""")
        for i, (name, t) in enumerate(topics, 1):
            con.execute("INSERT INTO topics VALUES (?, ?, ?, 'cdr', '')", (i, name, t["type"]))
    con.executemany("INSERT INTO messages(topic_id, timestamp, data) VALUES (?, ?, ?)", rows)
    con.commit()
    con.execute("VACUUM")
    con.close()


def rows_of(topics, keep=lambda ts: True):
    rows = []
    for i, (name, t) in enumerate(topics, 1):
        rows += [(i, int(ts), bytes.fromhex(h)) for ts, h in t["messages"] if keep(int(ts))]
    return sorted(rows, key=lambda r: r[1])


def metadata(folder, files, topics, count):
    with open(os.path.join(folder, "metadata.yaml"), "w") as f:
        f.write("rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n")
        f.write("  duration:\n    nanoseconds: 19800000000\n  starting_time:\n"
                "    nanoseconds_since_epoch: 1700000000000000000\n")
        f.write(f"  message_count: {count}\n  topics_with_message_count:\n")
        for name, t in topics:
            f.write(f"    - topic_metadata:\n        name: {name}\n        type: {t['type']}\n"
                    f"        serialization_format: cdr\n        offered_qos_profiles: ''\n"
                    f"      message_count: {len(t['messages'])}\n")
        f.write("  compression_format: ''\n  compression_mode: ''\n  relative_file_paths:\n")
        for name in files:
            f.write(f"    - {name}\n")


topics = list(payload.items())
if "--seeds" in sys.argv:
    db(os.path.join(out, "seed_humble.db3"), topics, rows_of(topics), jazzy=False)
    db(os.path.join(out, "seed_jazzy.db3"), topics, rows_of(topics), jazzy=True)
    sys.exit(0)
count = sum(len(t["messages"]) for _, t in topics)
humble = os.path.join(out, "humble_db3")
shutil.rmtree(humble, ignore_errors=True)
os.makedirs(humble)
db(os.path.join(humble, "humble_db3_0.db3"), topics, rows_of(topics), jazzy=False)
metadata(humble, ["humble_db3_0.db3"], topics, count)

db(os.path.join(out, "jazzy.db3"), topics, rows_of(topics), jazzy=True)

split = os.path.join(out, "split_db3")
shutil.rmtree(split, ignore_errors=True)
os.makedirs(split)
middle = 1700000010 * 10**9
db(os.path.join(split, "split_db3_0.db3"), topics, rows_of(topics, lambda ts: ts < middle), jazzy=True)
db(os.path.join(split, "split_db3_1.db3"), topics, rows_of(topics, lambda ts: ts >= middle), jazzy=True)
metadata(split, ["split_db3_0.db3", "split_db3_1.db3"], topics, count)

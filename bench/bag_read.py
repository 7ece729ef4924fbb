#!/usr/bin/python3
"""Python's side of the log-reading figure (scripts/bench.sh --only logs): a ROS 1 bag read with rosbag.

Reads the DVL and reference topics with rosbag.Bag(...).read_messages, every message's stamp and
linear velocity into lists (what a Python user's own reader does), and prints a JSON line with the
seconds of that loop (the interpreter's start and `import rosbag` not included) and the count.

    /usr/bin/python3 bench/bag_read.py BAG [--topics /dvl/twist,/nav/odom]
"""
import argparse
import json
import time


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("bag")
    p.add_argument("--topics", default="/dvl/twist,/nav/odom")
    a = p.parse_args()
    import rosbag
    t0 = time.perf_counter()
    t, v = [], []
    with rosbag.Bag(a.bag) as b:
        for _, m, _ in b.read_messages(topics=a.topics.split(",")):
            t.append(m.header.stamp.to_sec())
            lin = m.twist.twist.linear
            v.append((lin.x, lin.y, lin.z))
    print(json.dumps({"read_s": time.perf_counter() - t0, "messages": len(t)}))


if __name__ == "__main__":
    main()

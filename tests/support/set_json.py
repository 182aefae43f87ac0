#!/usr/bin/env python3
"""Sets one value in a JSON file, for tests that hand a program a damaged file:
    set_json.py FILE PATH VALUE     (PATH like frames.3.eye_left; VALUE is JSON)"""
import json
import sys

path, where, value = sys.argv[1], sys.argv[2].split("."), json.loads(sys.argv[3])
doc = json.load(open(path))
node = doc
for key in where[:-1]:
    node = node[int(key)] if isinstance(node, list) else node[key]
last = where[-1]
node[int(last) if isinstance(node, list) else last] = value
json.dump(doc, open(path, "w"))

#!/usr/bin/env python3
# Reads every key of a circlecal camera.yaml with OpenCV's Python FileStorage, as a user of
# cv2 would (matrices via .mat(), scalars via .real()/.string()), and prints them as JSON
# for tests/calib_writers_test.cpp to compare with what was written. Exit 2: a key that
# cv2 cannot read as expected (the message says which).
import json
import sys

import cv2

fs = cv2.FileStorage(sys.argv[1], cv2.FILE_STORAGE_READ)
if not fs.isOpened():
    sys.exit("cannot open " + sys.argv[1])
out = {}
root = fs.root()
for key in root.keys():
    node = fs.getNode(key)
    if node.isMap():  # !!opencv-matrix
        m = node.mat()
        if m is None:
            print(key + ": .mat() gave None", file=sys.stderr)
            sys.exit(2)
        out[key] = {"dtype": str(m.dtype), "rows": int(m.shape[0]),
                    "cols": int(m.shape[1]) if m.ndim > 1 else 1, "data": [float(v) for v in m.flatten()]}
    elif node.isInt():
        out[key] = int(node.real())
    elif node.isReal():
        out[key] = node.real()
    elif node.isString():
        out[key] = node.string()
    else:
        print(key + ": neither a matrix nor a scalar (a sequence cv2 cannot read with .mat())", file=sys.stderr)
        sys.exit(2)
fs.release()
print(json.dumps(out))

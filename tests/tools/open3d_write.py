# Another writer for the tests: Open3D (Debian's python3-open3d) writes the points of an
# x y z grey text file as PLY (ascii, binary) and PCD (ascii, binary, binary_compressed).
#   /usr/bin/python3 open3d_write.py POINTS.txt OUTDIR
import sys

import numpy as np
import open3d as o3d

rows = np.loadtxt(sys.argv[1])
cloud = o3d.geometry.PointCloud()
cloud.points = o3d.utility.Vector3dVector(rows[:, :3])
cloud.colors = o3d.utility.Vector3dVector(np.repeat(rows[:, 3:4], 3, axis=1))
out = sys.argv[2]
ok = all([
    o3d.io.write_point_cloud(f"{out}/o3d_ascii.ply", cloud, write_ascii=True),
    o3d.io.write_point_cloud(f"{out}/o3d_binary.ply", cloud, write_ascii=False),
    o3d.io.write_point_cloud(f"{out}/o3d_ascii.pcd", cloud, write_ascii=True),
    o3d.io.write_point_cloud(f"{out}/o3d_binary.pcd", cloud, write_ascii=False, compressed=False),
    o3d.io.write_point_cloud(f"{out}/o3d_compressed.pcd", cloud, write_ascii=False, compressed=True),
])
sys.exit(0 if ok else 1)

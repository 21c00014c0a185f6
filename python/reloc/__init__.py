"""ReLoc from Python: the in-process Localizer, the dataset readers and the DDS client.

    import reloc
    loc = reloc.Localizer("backbone.safetensors", scenes=["town.safetensors"], threads=2)
    seq = reloc.load_dataset("out/demo/data/town").sequence("test_00")
    r = loc.localize(seq.scan(0))            # or any (N, 3) / (N, 4) float buffer
    r.status, r.T_world_lidar, r.num_inliers, r.covariance
    reloc.translation_error(seq.pose(0), r.T_world_lidar)

Arrays (reloc.Array, reloc.PointCloud) expose the buffer protocol: memoryview(a).tolist() needs
nothing, numpy.asarray(a) works where numpy is installed. Poses are 4x4 T_world_lidar
(world <- lidar), row-major float64. C++ errors arrive as exceptions with their message:
reloc.IoError (an OSError), reloc.BundleError, reloc.DdsError, ValueError, TypeError.
"""
from ._reloc import *  # noqa: F401,F403  (the extension is the API; this file only names it)

#!/usr/bin/python3
"""Writes the tiny seed corpus of the libFuzzer targets (tests/fuzz/corpus/<target>/).

usage: make_corpus.py [OUT_DIR]   (default: the corpus folder next to this script)

Pure standard library, deterministic. Each seed is a small valid file of its format (a
few variants where the parser has branches: byte order, encodings, voxel types), so the
fuzzer starts inside the parser instead of at the first magic-number check. Every corpus
folder stays far below 20 KB. The VDB seed is written by make_vdb_seed.cpp (needs OpenVDB).
"""
import gzip
import os
import struct
import sys

OUT = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")


def put(target, name, data):
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def gz(data):
    # mtime=0 keeps the seeds byte-identical between runs
    return gzip.compress(data, compresslevel=9, mtime=0)


# ---- NIfTI-1 / NIfTI-2 ------------------------------------------------------------------
def nifti1(dims, datatype, bitpix, voxels, endian="<", slope=0.0, inter=0.0, sform=1, qform=0):
    h = bytearray(348)
    struct.pack_into(endian + "i", h, 0, 348)
    d = [len(dims)] + list(dims) + [1] * (7 - len(dims))
    struct.pack_into(endian + "8h", h, 40, *d)
    struct.pack_into(endian + "hh", h, 70, datatype, bitpix)
    struct.pack_into(endian + "8f", h, 76, 1.0, 0.9, 1.1, 2.5, 1, 1, 1, 1)
    struct.pack_into(endian + "f", h, 108, 352.0)
    struct.pack_into(endian + "ff", h, 112, slope, inter)
    struct.pack_into(endian + "hh", h, 252, qform, sform)
    struct.pack_into(endian + "6f", h, 256, 0.0, 0.0, 0.0, 10.0, -5.0, 2.0)  # quatern b,c,d, offsets
    struct.pack_into(endian + "4f", h, 280, 0.9, 0.0, 0.0, 10.0)
    struct.pack_into(endian + "4f", h, 296, 0.0, 1.1, 0.0, -5.0)
    struct.pack_into(endian + "4f", h, 312, 0.0, 0.0, 2.5, 2.0)
    h[344:348] = b"n+1\0"
    return bytes(h) + b"\0\0\0\0" + voxels


def nifti2(dims, datatype, bitpix, voxels):
    h = bytearray(540)
    struct.pack_into("<i", h, 0, 540)
    h[4:12] = b"n+2\0\r\n\x1a\n"
    struct.pack_into("<hh", h, 12, datatype, bitpix)
    d = [len(dims)] + list(dims) + [1] * (7 - len(dims))
    struct.pack_into("<8q", h, 16, *d)
    struct.pack_into("<8d", h, 104, 1.0, 1.0, 1.0, 1.0, 1, 1, 1, 1)
    struct.pack_into("<q", h, 168, 544)
    struct.pack_into("<i", h, 348, 0)  # qform_code
    struct.pack_into("<i", h, 352, 1)  # sform_code
    struct.pack_into("<4d", h, 400, 1.0, 0.0, 0.0, 0.0)
    struct.pack_into("<4d", h, 432, 0.0, 1.0, 0.0, 0.0)
    struct.pack_into("<4d", h, 464, 0.0, 0.0, 1.0, 0.0)
    return bytes(h) + b"\0\0\0\0" + voxels


u8 = bytes(range(4 * 3 * 2))
i16 = struct.pack("<24h", *[i * 100 - 1000 for i in range(24)])
f32 = struct.pack("<24f", *[i * 0.5 for i in range(24)])
put("nifti", "u8.nii", nifti1((4, 3, 2), 2, 8, u8))
put("nifti", "i16_qform.nii", nifti1((4, 3, 2), 4, 16, i16, sform=0, qform=1))
put("nifti", "f32_scaled.nii", nifti1((4, 3, 2), 16, 32, f32, slope=2.0, inter=-1.0))
put("nifti", "i16_big_endian.nii",
    nifti1((4, 3, 2), 4, 16, struct.pack(">24h", *[i * 100 - 1000 for i in range(24)]), endian=">"))
put("nifti", "i32.nii", nifti1((4, 3, 2), 8, 32, struct.pack("<24i", *range(24))))
put("nifti", "f64_2d.nii", nifti1((4, 3), 64, 64, struct.pack("<12d", *range(12))))
put("nifti", "u8_nifti2.nii", nifti2((4, 3, 2), 2, 8, u8))
put("nifti_gz", "u8.nii.gz", gz(nifti1((4, 3, 2), 2, 8, u8)))
put("nifti_gz", "f32.nii.gz", gz(nifti1((4, 3, 2), 16, 32, f32)))
put("nifti_gz", "u16_nifti2.nii.gz", gz(nifti2((4, 3, 2), 512, 16, struct.pack("<24H", *range(24)))))

# ---- NRRD ---------------------------------------------------------------------------------
NRRD_HEAD = ("NRRD0004\n# seed\ntype: {type}\ndimension: 3\nspace: left-posterior-superior\n"
             "sizes: 4 3 2\nspace directions: (0.9,0,0) (0,1.1,0) (0,0,2.5)\n"
             "space origin: (10,-5,2)\nendian: {endian}\nencoding: {enc}\n\n")
put("nrrd", "u8_raw.nrrd", NRRD_HEAD.format(type="uchar", endian="little", enc="raw").encode() + u8)
put("nrrd", "i16_raw_big.nrrd", NRRD_HEAD.format(type="short", endian="big", enc="raw").encode()
    + struct.pack(">24h", *range(-12, 12)))
put("nrrd", "f32_gzip.nrrd", NRRD_HEAD.format(type="float", endian="little", enc="gzip").encode() + gz(f32))
put("nrrd", "u16_ascii.nrrd", NRRD_HEAD.format(type="ushort", endian="little", enc="ascii").encode()
    + " ".join(str(i) for i in range(24)).encode() + b"\n")
put("nrrd", "f64_spacings.nrrd",
    b"NRRD0004\ntype: double\ndimension: 3\nsizes: 2 2 2\nspacings: 1 2 3\nendian: little\nencoding: raw\n\n"
    + struct.pack("<8d", *range(8)))

# ---- MetaImage ------------------------------------------------------------------------------
MHA_HEAD = ("ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = {msb}\n"
            "CompressedData = {comp}\nTransformMatrix = 1 0 0 0 1 0 0 0 1\nOffset = 10 -5 2\n"
            "ElementSpacing = 0.9 1.1 2.5\nDimSize = 4 3 2\nElementType = {type}\nElementDataFile = LOCAL\n")
put("metaimage", "u8.mha", MHA_HEAD.format(msb="False", comp="False", type="MET_UCHAR").encode() + u8)
put("metaimage", "i16_msb.mha", MHA_HEAD.format(msb="True", comp="False", type="MET_SHORT").encode()
    + struct.pack(">24h", *range(-12, 12)))
zdata = __import__("zlib").compress(f32, 9)
put("metaimage", "f32_zlib.mha",
    MHA_HEAD.format(msb="False", comp="True", type="MET_FLOAT").replace(
        "ElementDataFile", "CompressedDataSize = %d\nElementDataFile" % len(zdata)).encode() + zdata)


# ---- SEG-Y rev1: 3200 text + 400 binary + traces ------------------------------------------
def ibm(v):
    """IEEE double -> IBM System/360 single (big-endian bytes)."""
    if v == 0:
        return b"\0\0\0\0"
    sign = 0x80 if v < 0 else 0
    v = abs(v)
    exp = 64
    while v >= 1.0:
        v /= 16.0
        exp += 1
    while v < 1.0 / 16.0:
        v *= 16.0
        exp -= 1
    mant = int(v * (1 << 24)) & 0xFFFFFF
    return bytes([sign | exp]) + mant.to_bytes(3, "big")


def segy(fmt, ns=6, inlines=(10, 11), xlines=(100, 101, 102), little=False, skip=()):
    e = "<" if little else ">"
    text = ("C 1 SURFWRAP FUZZ SEED" + " " * 80)[:80] * 40
    binh = bytearray(400)
    struct.pack_into(e + "h", binh, 16, 4000)   # bytes 3217-3218 sample interval (us)
    struct.pack_into(e + "h", binh, 20, ns)     # 3221-3222 samples per trace
    struct.pack_into(e + "h", binh, 24, fmt)    # 3225-3226 format code
    struct.pack_into(e + "h", binh, 300, 0x0100)  # 3501-3502 revision 1
    struct.pack_into(e + "h", binh, 302, 1)     # fixed length traces
    out = bytearray(text.encode("ascii") + bytes(binh))
    for il in inlines:
        for xl in xlines:
            if (il, xl) in skip:
                continue
            th = bytearray(240)
            struct.pack_into(e + "h", th, 70, -100)  # scalar for coordinates
            struct.pack_into(e + "i", th, 180, (431000 + 30 * (il - 10) + 10 * (xl - 100)) * 100)  # CDP X 181
            struct.pack_into(e + "i", th, 184, (6478000 - 20 * (il - 10) + 40 * (xl - 100)) * 100)  # CDP Y 185
            struct.pack_into(e + "i", th, 188, il)   # 189 inline
            struct.pack_into(e + "i", th, 192, xl)   # 193 crossline
            struct.pack_into(e + "h", th, 108, 200)  # 109 delay recording time
            struct.pack_into(e + "h", th, 114, ns)   # 115 samples
            struct.pack_into(e + "h", th, 116, 4000)  # 117 interval
            vals = [il * 100 + xl + 0.5 * k for k in range(ns)]
            if fmt == 1:
                samples = b"".join(ibm(v) for v in vals)
            elif fmt == 5:
                samples = struct.pack(e + "%df" % ns, *vals)
            elif fmt == 3:
                samples = struct.pack(e + "%dh" % ns, *[int(v) % 30000 for v in vals])
            elif fmt == 8:
                samples = struct.pack(e + "%db" % ns, *[int(v) % 100 for v in vals])
            else:
                samples = struct.pack(e + "%di" % ns, *[int(v) for v in vals])
            out += th + samples
    return bytes(out)


# The 3600-byte file header dominates: three seeds keep the folder under 20 KB.
put("segy", "ibm.sgy", segy(1))
put("segy", "ieee_lsb_gap.sgy", segy(5, little=True, skip={(11, 101)}))
put("segy", "int16_one_inline.sgy", segy(3, inlines=(10,)))


# ---- DICOM: explicit VR little endian, one 4x3 slice ---------------------------------------
def elem(group, el, vr, value):
    if isinstance(value, str):
        value = value.encode()
        if len(value) % 2:
            value += b"\0" if vr == "UI" else b" "
    if vr in ("OB", "OW", "SQ", "UN", "UT"):
        return struct.pack("<HH2sHI", group, el, vr.encode(), 0, len(value)) + value
    return struct.pack("<HH2sH", group, el, vr.encode(), len(value)) + value


def dicom(rows=3, cols=4, z=0.0, uid="1.2.826.0.1.3680043.2.1125.1"):
    meta = elem(0x0002, 0x0001, "OB", b"\0\1") + elem(0x0002, 0x0002, "UI", "1.2.840.10008.5.1.4.1.1.4") \
        + elem(0x0002, 0x0003, "UI", uid + ".3") + elem(0x0002, 0x0010, "UI", "1.2.840.10008.1.2.1")
    head = b"\0" * 128 + b"DICM" + elem(0x0002, 0x0000, "UL", struct.pack("<I", len(meta))) + meta
    body = elem(0x0008, 0x0016, "UI", "1.2.840.10008.5.1.4.1.1.4") + elem(0x0008, 0x0018, "UI", uid + ".3") \
        + elem(0x0008, 0x0060, "CS", "MR") + elem(0x0020, 0x000D, "UI", uid + ".1") \
        + elem(0x0020, 0x000E, "UI", uid + ".2") + elem(0x0020, 0x0013, "IS", "1") \
        + elem(0x0020, 0x0032, "DS", "10\\-5\\%g" % z) + elem(0x0020, 0x0037, "DS", "1\\0\\0\\0\\1\\0") \
        + elem(0x0028, 0x0002, "US", struct.pack("<H", 1)) + elem(0x0028, 0x0004, "CS", "MONOCHROME2") \
        + elem(0x0028, 0x0010, "US", struct.pack("<H", rows)) + elem(0x0028, 0x0011, "US", struct.pack("<H", cols)) \
        + elem(0x0028, 0x0030, "DS", "1.1\\0.9") + elem(0x0028, 0x0100, "US", struct.pack("<H", 16)) \
        + elem(0x0028, 0x0101, "US", struct.pack("<H", 12)) + elem(0x0028, 0x0102, "US", struct.pack("<H", 11)) \
        + elem(0x0028, 0x0103, "US", struct.pack("<H", 0)) + elem(0x0028, 0x1052, "DS", "0") \
        + elem(0x0028, 0x1053, "DS", "1") \
        + elem(0x7FE0, 0x0010, "OW", struct.pack("<%dH" % (rows * cols), *range(rows * cols)))
    return head + body


put("dicom", "slice.dcm", dicom())

# ---- meshes ---------------------------------------------------------------------------------
TET_V = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
TET_T = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
put("mesh_tsurf", "tet.ts",
    "GOCAD TSurf 1\nHEADER {\nname: seed\n}\nGOCAD_ORIGINAL_COORDINATE_SYSTEM\nNAME Default\n"
    "ZPOSITIVE Depth\nEND_ORIGINAL_COORDINATE_SYSTEM\nTFACE\n"
    + "".join("VRTX %d %g %g %g\n" % (i + 1, *v) for i, v in enumerate(TET_V[:3]))
    + "PVRTX 4 0 0 1 7.5\n"
    + "".join("TRGL %d %d %d\n" % (a + 1, b + 1, c + 1) for a, b, c in TET_T)
    + "TFACE\nVRTX 5 5 5 5\nATOM 6 1\nVRTX 7 6 5 5\nTRGL 5 6 7\nEND\n")
put("mesh_obj", "tet.obj", "# seed\n" + "".join("v %g %g %g\n" % v for v in TET_V)
    + "vn 0 0 1\n" + "".join("f %d//1 %d//1 %d//1\n" % (a + 1, b + 1, c + 1) for a, b, c in TET_T)
    + "f -1 -2 -3\nf 1/1 2/2 3/3 4/4\n")
put("mesh_ply", "tet_binary.ply",
    b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
    b"property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
    + b"".join(struct.pack("<3f", *v) for v in TET_V)
    + b"".join(struct.pack("<B3i", 3, *t) for t in TET_T))
put("mesh_ply", "tet_ascii.ply",
    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
    + "".join("%g %g %g\n" % v for v in TET_V) + "".join("3 %d %d %d\n" % t for t in TET_T))
stl = bytearray(b"seed".ljust(80, b" ")) + struct.pack("<I", len(TET_T))
for t in TET_T:
    stl += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *TET_V[i]) for i in t) + b"\0\0"
put("mesh_stl", "tet_binary.stl", bytes(stl))
put("mesh_stl", "tri_ascii.stl",
    "solid seed\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\n"
    "endfacet\nendsolid seed\n")
put("mesh_vtp", "tet.vtp",
    '<?xml version="1.0"?>\n<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">\n'
    '<PolyData><Piece NumberOfPoints="4" NumberOfPolys="4">\n<Points>\n'
    '<DataArray type="Float32" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0 0 0 1</DataArray>\n'
    '</Points>\n<Polys>\n<DataArray type="Int32" Name="connectivity" format="ascii">0 2 1 0 1 3 0 3 2 1 2 3'
    '</DataArray>\n<DataArray type="Int32" Name="offsets" format="ascii">3 6 9 12</DataArray>\n</Polys>\n'
    '</Piece></PolyData>\n</VTKFile>\n')

# ---- Z-grids on the fuzz target grid (inline 100..107, crossline 200..210 step 2, 4 ms) -----
rows = ["%d %d %g" % (il, xl, 8 + 0.25 * (il - 100) + 0.5 * (xl - 200)) for il in range(100, 108)
        for xl in range(200, 212, 2)]
put("xyz", "survey.xyz", "# horizon seed\n" + "\n".join(rows[:20]) + "\n100 202 -999.25\n107 210 nan\n")
put("xyz", "world.xyz", "# x y z\n430000 6470000 12\n430025 6470005 16.5\n430020 6470030 -999.25\n")
put("xyz", "commas_tabs.xyz", "101\t204\t20\n102, 206, 24\n\n# trailing comment\n")
vals = [12.0 + 0.5 * i for i in range(8 * 6)]
vals[5] = 1e30
zl = "".join("%15.4f" % v + ("\n" if (i + 1) % 5 == 0 else "") for i, v in enumerate(vals)) + "\n"
put("zmap", "survey.zmap",
    "! seed\n! surfwrap: lattice is inline/crossline\n@seed HEADER, GRID, 5\n15, 1E+30, , 4, 1\n"
    "6, 8, 100, 107, 200, 210\n0.0, 0.0, 0.0\n@\n" + zl)
put("zmap", "world.zmap",
    "! world lattice\n@w HEADER, GRID, 5\n15, 1E+30, , 4, 1\n3, 2, 430000, 430025, 6470000, 6470050\n"
    "0.0, 0.0, 0.0\n@\n" + "".join("%15.4f" % v for v in [10, 11, 12, 13, 14, 1e30]) + "\n")


# ---- project files (the layout serializeProject writes) -------------------------------------
put("project", "small.swproj",
    "surfwrap-project 1\n# seed\nvolume demo:sphere\nvolume /data/ct scan.nii.gz\ntarget 0\n"
    "mesh horizon.ts\nzgrid top.zmap\nrange 100 200.5\nrange2 -3 -1\nprocess wrapping\n"
    "param elasticity 0.5\nparam permeability 0.7\nstep 12\ntighten 1\ncells 4 3\n0 0 0\n1 0 0\n-2 5 7\n"
    "basis 4 4\nv 0 0 0\nv 4 0 0\nv 0 4 0\nv 0 0 4\nt 0 2 1\nt 0 1 3\nt 0 3 2\nt 1 2 3\nend\n")
put("project", "empty_paint.swproj",
    "surfwrap-project 1\nvolume a.sgy\ntarget 0\nrange 0 1\nprocess draping\nstep -1\ntighten 0\n"
    "cells 0 0\nbasis 0 0\nend\n")

for t in sorted(os.listdir(OUT)):
    total = sum(os.path.getsize(os.path.join(OUT, t, f)) for f in os.listdir(os.path.join(OUT, t)))
    print("%-12s %6d bytes" % (t, total))

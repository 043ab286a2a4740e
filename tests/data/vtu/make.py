"""Writes the binary .vtu fixtures of tests/vtu_binary.rs from an ASCII state of thinsheet:
meshio's default binary (base64, zlib), meshio uncompressed, and ParaView's default layout
(appended raw, zlib, UInt64 headers) and its base64 variant, the last two by hand after the
VTK XML format description. Run: python3 tests/data/vtu/make.py SOURCE.vtu (needs meshio)."""
import base64, struct, sys, zlib, os
import meshio, numpy as np

src = sys.argv[1]
here = os.path.dirname(os.path.abspath(__file__))
m = meshio.read(src)
m.write(os.path.join(here, "meshio-binary-zlib.vtu"), binary=True, compression="zlib")
m.write(os.path.join(here, "meshio-binary-raw.vtu"), binary=True, compression=None)

def block(data, u64, zl):
    h = "<Q" if u64 else "<I"
    if not zl:
        return struct.pack(h, len(data)), data
    size = 4096
    chunks = [data[i:i + size] for i in range(0, len(data), size)] or [b""]
    comp = [zlib.compress(c) for c in chunks]
    last = len(chunks[-1]) if len(chunks[-1]) != size else 0
    head = struct.pack(h, len(chunks)) + struct.pack(h, size) + struct.pack(h, last)
    head += b"".join(struct.pack(h, len(c)) for c in comp)
    return head, b"".join(comp)

def appended(path, encoding):
    pts = np.asarray(m.points, dtype="<f8")
    tri = np.asarray(m.cells_dict["triangle"], dtype="<i8")
    arrays = [("Points", None, "Float64", 3, pts.tobytes()),
              ("Cells", "connectivity", "Int64", 1, tri.ravel().tobytes()),
              ("Cells", "offsets", "Int64", 1, (3 * np.arange(1, len(tri) + 1, dtype="<i8")).tobytes()),
              ("Cells", "types", "UInt8", 1, np.full(len(tri), 5, dtype="u1").tobytes())]
    for name, v in m.point_data.items():
        v = np.asarray(v, dtype="<f8")
        arrays.append(("PointData", name, "Float64", 1 if v.ndim == 1 else v.shape[1], v.tobytes()))
    blob, offsets = b"", []
    for a in arrays:
        head, payload = block(a[4], True, True)
        offsets.append(len(blob))
        blob += (base64.b64encode(head) + base64.b64encode(payload)) if encoding == "base64" else head + payload
    def da(i):
        sec, name, ty, nc, _ = arrays[i]
        nm = f' Name="{name}"' if name else ""
        return f'        <DataArray type="{ty}"{nm} NumberOfComponents="{nc}" format="appended" offset="{offsets[i]}"/>\n'
    x = '<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64" compressor="vtkZLibDataCompressor">\n'
    x += f'  <UnstructuredGrid>\n    <Piece NumberOfPoints="{len(pts)}" NumberOfCells="{len(tri)}">\n'
    x += "      <PointData>\n" + "".join(da(i) for i in range(4, len(arrays))) + "      </PointData>\n"
    x += "      <Points>\n" + da(0) + "      </Points>\n"
    x += "      <Cells>\n" + da(1) + da(2) + da(3) + "      </Cells>\n"
    x += f'    </Piece>\n  </UnstructuredGrid>\n  <AppendedData encoding="{encoding}">\n   _'
    with open(path, "wb") as f:
        f.write(x.encode() + blob + b"\n  </AppendedData>\n</VTKFile>\n")

appended(os.path.join(here, "paraview-appended-raw-zlib.vtu"), "raw")
appended(os.path.join(here, "paraview-appended-base64-zlib.vtu"), "base64")

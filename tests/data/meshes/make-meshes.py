#!/usr/bin/python3
"""Writes the small test meshes of tests/unit/test_mesh.c. The files are
committed; this script says how they were made. Run it from this folder."""
import base64, json, math, struct

def g(v):
    return ('%.6f' % v).rstrip('0').rstrip('.') or '0'

def write(name, text):
    with open(name, 'w') as f:
        f.write(text)

# A 10 x 10 plane at y = 0 as two triangles, wound to face up.
write('plane_2tri.obj', '# 10 x 10 plane, two triangles\n'
      'v 0 0 0\nv 10 0 0\nv 10 0 10\nv 0 0 10\n'
      'f 1 4 3\nf 1 3 2\n')

# The same plane as 8 x 8 cells of two triangles, every face with its own
# three vertices (as many exporters write them).
lines = ['# 10 x 10 plane, 128 triangles, vertices repeated per face']
faces = []
step = 10 / 8
for i in range(8):
    for j in range(8):
        x0, x1, z0, z1 = i * step, (i + 1) * step, j * step, (j + 1) * step
        for tri in (((x0, z0), (x0, z1), (x1, z1)), ((x0, z0), (x1, z1), (x1, z0))):
            base = len(lines)
            for x, z in tri:
                lines.append('v %s 0 %s' % (g(x), g(z)))
            faces.append('f %d %d %d' % (base, base + 1, base + 2))
write('plane_fine.obj', '\n'.join(lines + faces) + '\n')

# A bumpy 6 x 6 heightfield of shared vertices; quads in the even cells,
# pairs of triangles in the odd ones, and every other cell wound downward.
def height(x, z):
    return 0.3 * math.sin(x) * math.cos(z)
n = 7
lines = ['# 6 x 6 bumpy heightfield, half its faces wound the other way']
for i in range(n):
    for j in range(n):
        lines.append('v %s %s %s' % (g(i), g(height(i, j)), g(j)))
def vid(i, j):
    return i * n + j + 1
for i in range(n - 1):
    for j in range(n - 1):
        a, b, c, d = vid(i, j), vid(i, j + 1), vid(i + 1, j + 1), vid(i + 1, j)
        up = (i + j) % 2 == 0
        quad = [a, b, c, d] if up else [a, d, c, b]
        if (i * 3 + j) % 2 == 0:
            lines.append('f %d %d %d %d' % tuple(quad))
        else:
            lines.append('f %d %d %d' % (quad[0], quad[1], quad[2]))
            lines.append('f %d %d %d' % (quad[0], quad[2], quad[3]))
write('winding_mixed.obj', '\n'.join(lines) + '\n')

# A cube of side 4 centred on (0, 2, 0), every facet wound inward and its
# stored normal pointing inward too: the import must not believe either.
corners = [(x, y, z) for x in (-2, 2) for y in (0, 4) for z in (-2, 2)]
quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
out = ['solid inward_cube']
for q in quads:
    p = [corners[k] for k in q]
    centre = [sum(c[a] for c in p) / 4 for a in range(3)]
    for tri in ((p[0], p[1], p[2]), (p[0], p[2], p[3])):
        # wind each facet so its normal points toward the cube's centre
        e1 = [tri[1][a] - tri[0][a] for a in range(3)]
        e2 = [tri[2][a] - tri[0][a] for a in range(3)]
        nrm = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
               e1[0] * e2[1] - e1[1] * e2[0]]
        inward = [0 - centre[0], 2 - centre[1], 0 - centre[2]]
        if sum(nrm[a] * inward[a] for a in range(3)) < 0:
            tri = (tri[0], tri[2], tri[1])
        length = math.sqrt(sum(c * c for c in inward))
        out.append('  facet normal %s %s %s' % tuple(g(c / length) for c in inward))
        out.append('    outer loop')
        for v in tri:
            out.append('      vertex %s %s %s' % tuple(g(c) for c in v))
        out.append('    endloop')
        out.append('  endfacet')
out.append('endsolid inward_cube')
write('cube_inward.stl', '\n'.join(out) + '\n')

# A 4 x 4 hill of quads in ASCII PLY, wound to face down.
n = 5
verts = []
for i in range(n):
    for j in range(n):
        x, z = i * 2.0 - 4, j * 2.0 - 4
        verts.append((x, 2.0 * math.exp(-(x * x + z * z) / 8), z))
faces = []
for i in range(n - 1):
    for j in range(n - 1):
        a, b, c, d = i * n + j, i * n + j + 1, (i + 1) * n + j + 1, (i + 1) * n + j
        faces.append((a, d, c, b))  # clockwise seen from above
ply = ['ply', 'format ascii 1.0', 'comment a hill, faces wound downward',
       'element vertex %d' % len(verts), 'property float x', 'property float y',
       'property float z', 'element face %d' % len(faces),
       'property list uchar int vertex_indices', 'end_header']
ply += ['%s %s %s' % tuple(g(c) for c in v) for v in verts]
ply += ['4 %d %d %d %d' % f for f in faces]
write('hill_down.ply', '\n'.join(ply) + '\n')

def gltf(name, positions, indices, nodes, scene_nodes, comment):
    pos = b''.join(struct.pack('<3f', *p) for p in positions)
    idx = b''.join(struct.pack('<H', i) for i in indices)
    idx += b'\0' * (-len(idx) % 4)
    data = pos + idx
    lo = [min(p[a] for p in positions) for a in range(3)]
    hi = [max(p[a] for p in positions) for a in range(3)]
    doc = {
        'asset': {'version': '2.0', 'generator': comment},
        'scene': 0,
        'scenes': [{'nodes': scene_nodes}],
        'nodes': nodes,
        'meshes': [{'primitives': [{'attributes': {'POSITION': 0}, 'indices': 1, 'mode': 4}]}],
        'buffers': [{'byteLength': len(data), 'uri': 'data:application/octet-stream;base64,'
                     + base64.b64encode(data).decode()}],
        'bufferViews': [{'buffer': 0, 'byteOffset': 0, 'byteLength': len(pos), 'target': 34962},
                        {'buffer': 0, 'byteOffset': len(pos), 'byteLength': len(indices) * 2,
                         'target': 34963}],
        'accessors': [{'bufferView': 0, 'componentType': 5126, 'count': len(positions),
                       'type': 'VEC3', 'min': lo, 'max': hi},
                      {'bufferView': 1, 'componentType': 5123, 'count': len(indices),
                       'type': 'SCALAR'}],
    }
    write(name, json.dumps(doc, indent=1) + '\n')

# A 6 x 6 quad tilted 30 degrees about x, wound to face down.
c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
quad = [(x, z * s, z * c) for x, z in ((-3, -3), (3, -3), (3, 3), (-3, 3))]
gltf('quad_tilted.gltf', quad, [0, 1, 2, 0, 2, 3], [{'mesh': 0}], [0],
     'footfall test: 6 x 6 quad tilted 30 degrees about x')

# A flat 4 x 4 quad used twice: once as is, once under a parent node that
# moves it to (100, 5, -20) and a child node that turns it 30 degrees
# about z and doubles its size.
flat = [(-2, 0, -2), (2, 0, -2), (2, 0, 2), (-2, 0, 2)]
half = math.radians(30) / 2
nodes = [{'name': 'plain', 'mesh': 0},
         {'name': 'moved', 'translation': [100, 5, -20], 'children': [2]},
         {'name': 'turned', 'rotation': [0, 0, math.sin(half), math.cos(half)],
          'scale': [2, 2, 2], 'mesh': 0}]
gltf('quad_nodes.gltf', flat, [0, 2, 1, 0, 3, 2], nodes, [0, 1],
     'footfall test: one quad, two instances, one moved, turned and scaled')

write('lines_points.obj', '# only a polyline and points: no surface\n'
      'v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nl 1 2 3 4\np 1\np 3\n')
write('empty.obj', '# nothing here\n')
write('degenerate.obj', '# triangles of zero area only\n'
      'v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 2 3\nf 2 3 4\nf 1 1 2\n')
write('broken.gltf', '{"asset": {"version": "2.0"}, "meshes": [ {"primitives": \n')
# Files assimp recognises and refuses. (Not a cut-short ASCII STL: assimp
# 5.2 leaks the mesh it was building when that parse fails, assimp#5946.)
write('badindex.ply', 'ply\nformat ascii 1.0\ncomment a face names vertex 7 of 3\n'
      'element vertex 3\nproperty float x\nproperty float y\nproperty float z\n'
      'element face 1\nproperty list uchar int vertex_indices\nend_header\n'
      '0 0 0\n1 0 0\n0 0 1\n3 0 1 7\n')
write('broken.dae', '<?xml version="1.0"?>\n<COLLADA xmlns="http://www.collada.org/2005/11/'
      'COLLADASchema" version="1.4.1"><asset><unit meter="1"/></asset><library_geometries>'
      '<geometry id="g"><mesh><source id="p"><float_array id="pa" count="9">0 0 0 1 0')
write('shortbuf.gltf', json.dumps({
    'asset': {'version': '2.0', 'generator': 'footfall test: a 36-byte buffer holding 3'},
    'scene': 0, 'scenes': [{'nodes': [0]}], 'nodes': [{'mesh': 0}],
    'meshes': [{'primitives': [{'attributes': {'POSITION': 0}}]}],
    'accessors': [{'bufferView': 0, 'componentType': 5126, 'count': 3, 'type': 'VEC3'}],
    'bufferViews': [{'buffer': 0, 'byteLength': 36}],
    'buffers': [{'byteLength': 36, 'uri': 'data:application/octet-stream;base64,AAAA'}]}) + '\n')

# A closed slab 4 x 4 and 0.1 thick (thinner than the separation the test
# uses), its eight corners shared by its twelve triangles.
corners = [(x, y, z) for x in (-2, 2) for y in (0, 0.1) for z in (-2, 2)]
lines = ['# a closed slab 4 x 4 x 0.1']
lines += ['v %s %s %s' % tuple(g(c) for c in v) for v in corners]
for q in quads:
    a, b, c, d = (k + 1 for k in q)
    lines.append('f %d %d %d %d' % (a, b, c, d))
write('slab.obj', '\n'.join(lines) + '\n')

# The cube again, each face a 4 x 4 grid of quads split in two, every
# triangle wound inward, with one triangle missing from the top: a shell
# with a hole, which must still be turned to face outward.
def face_grid(origin, u, v):
    return [[tuple(origin[a] + u[a] * i / 4 + v[a] * j / 4 for a in range(3))
             for j in range(5)] for i in range(5)]
faces_uv = [((-2, 0, -2), (4, 0, 0), (0, 0, 4)), ((-2, 4, -2), (4, 0, 0), (0, 0, 4)),
            ((-2, 0, -2), (0, 4, 0), (0, 0, 4)), ((2, 0, -2), (0, 4, 0), (0, 0, 4)),
            ((-2, 0, -2), (4, 0, 0), (0, 4, 0)), ((-2, 0, 2), (4, 0, 0), (0, 4, 0))]
lines = ['# cube of side 4, faces 4 x 4 grids wound inward, one top triangle missing']
tris = []
for origin, u, v in faces_uv:
    grid = face_grid(origin, u, v)
    for i in range(4):
        for j in range(4):
            for tri in ((grid[i][j], grid[i + 1][j], grid[i + 1][j + 1]),
                        (grid[i][j], grid[i + 1][j + 1], grid[i][j + 1])):
                e1 = [tri[1][a] - tri[0][a] for a in range(3)]
                e2 = [tri[2][a] - tri[0][a] for a in range(3)]
                nrm = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                       e1[0] * e2[1] - e1[1] * e2[0]]
                inward = [-tri[0][0], 2 - tri[0][1], -tri[0][2]]
                if sum(nrm[a] * inward[a] for a in range(3)) < 0:
                    tri = (tri[0], tri[2], tri[1])
                tris.append(tri)
del tris[32 + 2 * (4 * 1 + 2)]  # a triangle inside the top face
verts = {}
for tri in tris:
    for p in tri:
        if p not in verts:
            verts[p] = len(verts) + 1
            lines.append('v %s %s %s' % tuple(g(c) for c in p))
for tri in tris:
    lines.append('f %d %d %d' % tuple(verts[p] for p in tri))
write('cube_holed.obj', '\n'.join(lines) + '\n')

# The tilted quad again, as binary glTF: the same floats, so the same
# samples, byte for byte.
def glb(name, gltf_name):
    doc = json.load(open(gltf_name))
    uri = doc['buffers'][0].pop('uri')
    data = base64.b64decode(uri.split(',', 1)[1])
    text = json.dumps(doc, separators=(',', ':')).encode()
    text += b' ' * (-len(text) % 4)
    data += b'\0' * (-len(data) % 4)
    body = (struct.pack('<I4s', len(text), b'JSON') + text
            + struct.pack('<I4s', len(data), b'BIN\0') + data)
    with open(name, 'wb') as f:
        f.write(struct.pack('<4sII', b'glTF', 2, 12 + len(body)) + body)
glb('quad_tilted.glb', 'quad_tilted.gltf')

# A 4 x 4 quad in Collada, wound to face down, under a node that moves it
# to (10, 3, -5).
write('quad_moved.dae', '''<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Y_UP</up_axis></asset>
  <library_geometries>
    <geometry id="quad" name="quad">
      <mesh>
        <source id="quad-positions">
          <float_array id="quad-positions-array" count="12">-2 0 -2 2 0 -2 2 0 2 -2 0 2</float_array>
          <technique_common>
            <accessor source="#quad-positions-array" count="4" stride="3">
              <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
            </accessor>
          </technique_common>
        </source>
        <vertices id="quad-vertices"><input semantic="POSITION" source="#quad-positions"/></vertices>
        <polylist count="1">
          <input semantic="VERTEX" source="#quad-vertices" offset="0"/>
          <vcount>4</vcount>
          <p>0 1 2 3</p>
        </polylist>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="scene" name="scene">
      <node id="moved" name="moved">
        <translate>10 3 -5</translate>
        <instance_geometry url="#quad"/>
      </node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
''')

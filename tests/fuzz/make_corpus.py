#!/usr/bin/env python3
"""Writes the seed corpus of the fuzz targets (tests/fuzz/corpus/<target>/):
small valid requests and near-valid ones that break one rule each, in the
formats the targets read (fuzz_*.cpp). Deterministic; rerun after changing
it and check the files in. Inputs that crashed a target go to
tests/fuzz/crashes/<target>/ by hand, never here."""

import json
import os
import shutil
import struct

HERE = os.path.dirname(os.path.abspath(__file__))


def write(target, name, data):
    d = os.path.join(HERE, "corpus", target)
    os.makedirs(d, exist_ok=True)
    if isinstance(data, str):
        data = data.encode("utf-8")
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def line(obj):
    return json.dumps(obj, separators=(",", ":"))


# ---- JSON requests ------------------------------------------------------------

MESH1 = {"positions": [0, 0, 0], "normals": [0, 0, 1]}
MESH2 = {"positions": [0.0, 0.0, 0.0, 1.0, 2.0, 3.0], "normals": [0.0, 0.0, 1.0, 0.0, 0.7071, 0.7071]}
EXAMPLE = {
    "id": 17,
    "op": "light",
    "mesh": dict(MESH2, colors=[1, 0, 0, 1, 0, 1, 0, 1]),
    "modelview": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1],
    "normalize": False,
    "rescale_normal": False,
    "material": {
        "front": {"emission": [0, 0, 0, 1], "ambient": [0.2, 0.2, 0.2, 1], "diffuse": [0.8, 0.8, 0.8, 1],
                  "specular": [0, 0, 0, 1], "shininess": 0},
        "back": {"diffuse": [0.2, 0.9, 0.3, 1]},
    },
    "lights": [{"ambient": [0, 0, 0, 1], "diffuse": [1, 1, 1, 1], "specular": [1, 1, 1, 1],
                "position": [0, 0, 1, 0], "spot_direction": [0, 0, -1], "spot_exponent": 0,
                "spot_cutoff": 180, "attenuation": [1, 0, 0]}],
    "light_model": {"ambient": [0.2, 0.2, 0.2, 1], "local_viewer": False, "two_side": False,
                    "color_control": "single_color"},
    "color_material": {"face": "front_and_back", "mode": "ambient_and_diffuse"},
    "output": {"clamp": True},
}
BUSY = {
    "id": "busy-1",
    "mesh": dict(MESH2, colors=[1, 0.5, 0.25, 1, 0, 1, 0, 0.5]),
    "modelview": [2, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 1, 0, 1, -2, -5, 1],
    "normalize": True,
    "rescale_normal": True,
    "material": {"front": {"specular": [1, 1, 1, 1], "shininess": 128}, "back": {"emission": [0.1, 0, 0, 1]}},
    "lights": [{"position": [1, 1, 1, 1], "spot_cutoff": 90, "spot_exponent": 128, "attenuation": [0, 0, 1]},
               {"diffuse": [0.5, 0.5, 0.5, 1], "position": [0, 0, 0, 1], "spot_cutoff": 0}],
    "light_model": {"local_viewer": True, "two_side": True, "color_control": "separate_specular_color"},
    "color_material": {"face": "back", "mode": "specular"},
    "output": {"clamp": True, "format": "unorm8"},
}


def json_requests():
    t = "fuzz_json_request"
    write(t, "health", line({"id": 1, "op": "health"}))
    write(t, "info_string_id", line({"id": "a\u00e9\"\\\n", "op": "info"}))
    write(t, "stats_double_id", '{"id":-1.5e300,"op":"stats"}')
    write(t, "minimal_light", line({"id": 2, "lights": [{}], "mesh": MESH1}))
    write(t, "job_format_example", line(EXAMPLE))
    write(t, "busy_scene", line(BUSY))
    write(t, "unclamped", line({"id": 3, "mesh": MESH2, "output": {"clamp": False},
                                "material": {"front": {"emission": [3e38, -3e38, 1, 1]}}}))
    write(t, "no_lights_no_vertices", line({"lights": [], "mesh": {"positions": [], "normals": []}}))
    write(t, "negative_zero", '{"mesh":{"positions":[-0.0,-0e0,-0.0e5],"normals":[0,-0.0,1]}}')
    write(t, "pipelined", "\r\n".join([line({"id": 1, "op": "health"}), " ",
                                       line({"id": 2, "mesh": MESH1}), '{"id":3'] ) + "\n")
    # One broken rule each.
    near = {
        "cutoff_95": {"lights": [{"spot_cutoff": 95}]},
        "cutoff_180_ulp": {"lights": [{"spot_cutoff": 180.00001}]},
        "shininess_129": {"material": {"front": {"shininess": 129}}},
        "attenuation_zero": {"lights": [{"attenuation": [0, 0, 0]}]},
        "attenuation_negative": {"lights": [{"attenuation": [1, -1e-30, 0]}]},
        "projective": {"modelview": [1, 0, 0, 1, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]},
        "singular": {"modelview": [1, 0, 0, 0, 2, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]},
        "beyond_float": {"material": {"back": {"ambient": [1e39, 0, 0, 1]}}},
        "unknown_field": {"lights": [{"positoin": [0, 0, 1, 0]}]},
        "wrong_type": {"normalize": 1},
        "bad_enum": {"light_model": {"color_control": "separate"}},
        "unorm8_unclamped": {"output": {"clamp": False, "format": "unorm8"}},
        "colors_without_color_material": {"mesh": dict(MESH1, colors=[1, 1, 1, 1])},
        "color_material_without_colors": {"color_material": {}},
        "nine_lights": {"lights": [{}] * 9},
        "vec3_of_2": {"lights": [{"spot_direction": [0, 1]}]},
    }
    for name, fields in near.items():
        obj = {"id": name, "mesh": MESH1}
        obj.update(fields)
        write(t, name, line(obj))
    write(t, "too_many_vertices", line({"id": 5, "mesh": {"positions": [0] * 303, "normals": [0] * 303}}))
    write(t, "normals_short", line({"id": 6, "mesh": {"positions": [0, 0, 0, 1, 1, 1], "normals": [0, 0, 1]}}))
    write(t, "mesh_missing", line({"id": 7}))
    write(t, "health_with_job_field", line({"id": 8, "op": "health", "normalize": True}))
    write(t, "id_object", '{"id":{"a":1},"op":"health"}')
    write(t, "integer_beyond_64_bits", '{"id":123456789012345678901234567890,"op":"health"}')
    write(t, "not_an_object", '[1,2,3]')
    write(t, "truncated", line(EXAMPLE)[:57])
    write(t, "bad_utf8", b'{"id":"\xc3\x28","op":"health"}')
    write(t, "surrogate_escape", '{"id":"\\ud83d\\ude00 \\ud800","op":"health"}')
    write(t, "nested", "[" * 200 + "]" * 200)


# ---- binary frames --------------------------------------------------------------

def frame(envelope, sections, version=1, flags=0, count=None):
    """sections: (kind, format, payload bytes[, declared size])"""
    env = envelope.encode("utf-8") if isinstance(envelope, str) else envelope
    head = b"FFLB" + struct.pack("<HHII", version, len(sections) if count is None else count, len(env), flags)
    table = b"".join(struct.pack("<IIQ", s[0], s[1], s[3] if len(s) > 3 else len(s[2])) for s in sections)
    return head + table + env + b"".join(s[2] for s in sections)


def floats(*v):
    return struct.pack("<%df" % len(v), *v)


def binary_frames():
    t = "fuzz_binary_request"
    pos = floats(0, 0, 0, 1, 2, 3, -1, 0.5, 1e-30)
    nrm = floats(0, 0, 1, 0, 0.7071, 0.7071, 1, 0, 0)
    col = floats(1, 0, 0, 1, 0, 1, 0, 1, 0.5, 0.5, 0.5, 0.5)
    envelope = line({k: v for k, v in EXAMPLE.items() if k != "mesh"})
    plain = line({"id": 9, "lights": [{}, {"diffuse": [1, 0, 0, 1]}]})
    write(t, "valid_no_colors", frame(plain, [(1, 1, pos), (2, 1, nrm)]))
    write(t, "valid_colors", frame(envelope, [(1, 1, pos[:24]), (2, 1, nrm[:24]), (3, 1, col[:32])]))
    write(t, "valid_sections_reordered", frame(plain, [(2, 1, nrm), (1, 1, pos)]))
    write(t, "zero_vertices", frame('{"id":"z"}', [(1, 1, b""), (2, 1, b"")]))
    busy = {k: v for k, v in BUSY.items() if k != "mesh"}
    write(t, "busy_scene", frame(line(busy), [(1, 1, pos[:24]), (2, 1, nrm[:24]), (3, 1, col[:32])]))
    write(t, "two_frames_and_a_line",
          frame(plain, [(1, 1, pos), (2, 1, nrm)]) + b"\n " + frame('{"id":2}', [(1, 1, b""), (2, 1, b"")]) +
          (line({"id": 3, "op": "health"}) + "\n").encode())
    # One broken rule each.
    write(t, "version_2", frame(plain, [(1, 1, pos), (2, 1, nrm)], version=2))
    write(t, "nine_sections", frame(plain, [(1, 1, b"")] * 9))
    write(t, "flags", frame(plain, [(1, 1, pos), (2, 1, nrm)], flags=1))
    write(t, "response_kind", frame(plain, [(1, 1, pos), (16, 1, nrm)]))
    write(t, "unorm8_section", frame(plain, [(1, 2, pos), (2, 1, nrm)]))
    write(t, "positions_twice", frame(plain, [(1, 1, pos), (1, 1, pos), (2, 1, nrm)]))
    write(t, "normals_missing", frame(plain, [(1, 1, pos)]))
    write(t, "not_12_per_vertex", frame(plain, [(1, 1, pos[:13]), (2, 1, nrm[:13])]))
    write(t, "normals_short", frame(plain, [(1, 1, pos), (2, 1, nrm[:24])]))
    write(t, "colors_short", frame(envelope, [(1, 1, pos[:24]), (2, 1, nrm[:24]), (3, 1, col[:16])]))
    write(t, "over_vertex_limit", frame(plain, [(1, 1, b"", 101 * 12), (2, 1, b"", 101 * 12)]))
    write(t, "over_message_limit", frame('{"id":"big"}', [(1, 1, b"", 4000), (2, 1, b"", 4000), (3, 1, b"", 8000)]))
    write(t, "huge_declared", frame('{"id":1}', [(1, 1, b"", 2**64 - 12), (2, 1, b"", 2**64 - 12)]))
    write(t, "mesh_in_envelope", frame(line({"id": 4, "mesh": MESH1}), [(1, 1, pos), (2, 1, nrm)]))
    write(t, "colors_without_color_material", frame(plain, [(1, 1, pos), (2, 1, nrm), (3, 1, col)]))
    write(t, "envelope_not_json", frame("{\"id\":5,", [(1, 1, pos), (2, 1, nrm)]))
    write(t, "nan_position", frame(plain, [(1, 1, floats(float("nan"), 0, 0)), (2, 1, floats(0, 0, 1))]))
    write(t, "inf_normal", frame(plain, [(1, 1, floats(0, 0, 0)), (2, 1, floats(0, float("inf"), 1))]))
    write(t, "health_op", frame('{"id":6,"op":"health"}', [(1, 1, b""), (2, 1, b"")]))
    write(t, "truncated", frame(plain, [(1, 1, pos), (2, 1, nrm)])[:70])
    write(t, "json_line", line({"id": 1, "mesh": MESH1}) + "\n")


# ---- typed jobs for fuzz_validate ------------------------------------------------

# Operation codes and special-number tags of fuzz_validate.cpp.
MODELVIEW, MATERIAL, ADD_LIGHT, REMOVE_LIGHT, LIGHT, LIGHT_MODEL, COLOR_MATERIAL, OUTPUT, NORMALS, VERTICES, \
    COLORS, VERTEX = range(12)
SPECIALS = ["0", "-0", "1", "-1", "0.5", "2", "90", "180", "128", "128+", "90+", "180-", "-tiny", "tiny", "FLT_MIN",
            "FLT_MAX", "-FLT_MAX", "inf", "-inf", "nan", "1e-20", "1e20", "1e38", "sqrt1/2", "3", "-1e30", "1e-7"]


def num(x):
    if isinstance(x, str):
        return bytes([64 + SPECIALS.index(x)])
    return b"\x00" + struct.pack("<f", x)


def light_field(i, field, component, value):
    # field: 0 ambient 1 diffuse 2 specular 3 position 4 spot_direction 5 spot_exponent 6 spot_cutoff 7 attenuation
    return bytes([LIGHT, i, field, component]) + num(value)


def material_field(back, prop, component, value):
    # prop: 0 emission 1 ambient 2 diffuse 3 specular 4 shininess
    return bytes([MATERIAL, (1 if back else 0) | (prop << 1) | (component << 4)]) + num(value)


def typed_jobs():
    t = "fuzz_validate"
    write(t, "default", b"")
    write(t, "cutoff_90", light_field(0, 6, 0, "90"))
    write(t, "cutoff_90_ulp", light_field(0, 6, 0, "90+"))
    write(t, "cutoff_below_180", light_field(0, 6, 0, "180-"))
    write(t, "cutoff_nan", light_field(0, 6, 0, "nan"))
    write(t, "shininess_128", material_field(False, 4, 0, "128"))
    write(t, "shininess_128_ulp", material_field(True, 4, 0, "128+"))
    write(t, "spot_exponent_negative_tiny", light_field(0, 5, 0, "-tiny"))
    write(t, "attenuation_zero", light_field(0, 7, 0, "0"))
    write(t, "attenuation_negative_zero", light_field(0, 7, 0, "-0") + light_field(0, 7, 2, "1"))
    write(t, "projective", bytes([MODELVIEW, 3]) + num("1"))
    write(t, "w_zero", bytes([MODELVIEW, 15]) + num("0"))
    write(t, "w_minus_two", bytes([MODELVIEW, 15]) + num(-2.0))
    write(t, "singular", bytes([MODELVIEW, 5]) + num("0"))
    write(t, "tiny_scale", bytes([MODELVIEW, 0]) + num("tiny") + bytes([MODELVIEW, 5]) + num("tiny"))
    write(t, "position_inf", bytes([VERTEX, 0, 1]) + num("inf"))
    write(t, "color_nan", bytes([COLOR_MATERIAL, 1, COLORS, VERTEX, 2, 3]) + num("nan"))
    write(t, "color_material_without_colors", bytes([COLOR_MATERIAL, 5]))
    write(t, "colors_without_color_material", bytes([COLORS]))
    write(t, "unorm8_unclamped", bytes([OUTPUT, 3]))
    write(t, "unorm8", bytes([OUTPUT, 2, VERTICES, 7]))
    write(t, "everything_on",
          bytes([LIGHT_MODEL, 1, LIGHT_MODEL, 2, LIGHT_MODEL, 3, NORMALS, 3, COLOR_MATERIAL, 7, COLORS,
                 VERTICES, 7, ADD_LIGHT, ADD_LIGHT]) +
          light_field(1, 3, 3, "1") + light_field(1, 6, 0, "90") + light_field(2, 5, 0, "128") +
          material_field(False, 3, 0, "1") + material_field(True, 4, 0, "2"))
    write(t, "unclamped_huge",
          bytes([OUTPUT, 1]) + material_field(False, 0, 0, "FLT_MAX") + material_field(False, 0, 1, "-FLT_MAX") +
          bytes([LIGHT_MODEL, 0]) + num("FLT_MAX"))
    write(t, "vertex_at_light", light_field(0, 3, 3, "1") + light_field(0, 3, 2, "0") + light_field(0, 7, 0, "0") +
          light_field(0, 7, 2, "1"))
    write(t, "local_viewer_at_eye", bytes([LIGHT_MODEL, 1, VERTEX, 0, 2]) + num("0"))
    write(t, "no_lights", bytes([REMOVE_LIGHT, VERTICES, 0]))
    write(t, "eight_lights", bytes([ADD_LIGHT] * 8))


def main():
    shutil.rmtree(os.path.join(HERE, "corpus"), ignore_errors=True)
    json_requests()
    binary_frames()
    typed_jobs()
    for t in sorted(os.listdir(os.path.join(HERE, "corpus"))):
        print(t, len(os.listdir(os.path.join(HERE, "corpus", t))), "inputs")


if __name__ == "__main__":
    main()

# Imports baked GLBs with Blender's own glTF importer (Blender as a Python module: pip's
# `bpy`, headless) and prints what a Blender user gets, one JSON line per file prefixed with
# GABORNORM_BLENDER (Blender prints its own lines too): per mesh object its vertex count and
# attributes (name, domain, type, length, and for float scalars their range), per material
# what its Principled BSDF's Base Color input is linked to, and the images Blender loaded.
# The files after --unused are imported with "Import Unused Materials & Images" (a gray16
# bake's texture is data no material uses: Blender loads it only then).
#
# Blender 5.0 and 5.1's importer pairs several custom attributes with their data in the
# order of a Python set, which changes with every process's hash seed: a file with custom
# attributes of different sizes (_CONTRAST, _DIRECTION, _SOURCE_COLOR_0) fails to import at
# random ("all the input array dimensions ... must match exactly"), KhronosGroup/glTF-Blender-IO
# issue 2658, fixed by pull request 2665 for Blender 5.2. With --fix-2658 this script applies
# that two-line fix to the loaded importer when it has the bug (and says so in its output),
# so that what is checked is the file, not the seed.
#
# Usage: python3 blender_import.py [--fix-2658] FILE.glb... [--unused FILE.glb...]
import inspect
import json
import sys

import bpy


def fix_2658():
    """Applies glTF-Blender-IO's fix for issue 2658 (a dict, not a set, of custom
    attributes) to the importer's mesh module; returns whether the module had the bug."""
    import io_scene_gltf2.blender.imp.mesh as module

    source = inspect.getsource(module)
    buggy = ("attributes = set({})", "attributes.update(set(custom_attrs))")
    fixed = ("attributes = {}", "attributes.update(dict.fromkeys(custom_attrs))")
    if not all(line in source for line in buggy):
        return False
    for old, new in zip(buggy, fixed):
        source = source.replace(old, new)
    # Redefined in place: the importer's classes look the functions up in this namespace.
    exec(compile(source, module.__file__, "exec"), module.__dict__)
    return True


def float_stats(attribute):
    values = [0.0] * len(attribute.data)
    attribute.data.foreach_get("value", values)
    if not values:
        return None
    return {"min": min(values), "max": max(values), "mean": sum(values) / len(values)}


def base_colour_link(material):
    tree = material.node_tree
    principled = [n for n in tree.nodes if n.type == "BSDF_PRINCIPLED"] if tree else []
    out = {"material": material.name, "principled": bool(principled)}
    if not principled:
        return out
    links = principled[0].inputs["Base Color"].links
    out["linked"] = bool(links)
    if not links:
        out["default"] = list(principled[0].inputs["Base Color"].default_value)
        return out
    node = links[0].from_node
    out["from_node"] = node.type
    out["from_socket"] = links[0].from_socket.name
    if node.type == "TEX_IMAGE" and node.image is not None:
        image = node.image
        out["image"] = {
            "name": image.name,
            "size": list(image.size),
            "colour_space": image.colorspace_settings.name,
            "packed": image.packed_file is not None,
        }
    return out


def report(path, unused):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    try:
        result = sorted(
            bpy.ops.import_scene.gltf(filepath=path, import_unused_materials=unused)
        )
    except RuntimeError as error:
        return {"file": path, "result": ["ERROR"], "error": str(error)[-400:]}
    out = {"file": path, "result": result, "meshes": [], "materials": []}
    materials = set()
    for obj in bpy.data.objects:
        if obj.type != "MESH":
            continue
        mesh = obj.data
        attributes = []
        for attribute in mesh.attributes:
            entry = {
                "name": attribute.name,
                "domain": attribute.domain,
                "data_type": attribute.data_type,
                "length": len(attribute.data),
            }
            if attribute.name.startswith("_") and attribute.data_type == "FLOAT":
                entry["stats"] = float_stats(attribute)
            attributes.append(entry)
        out["meshes"].append(
            {
                "object": obj.name,
                "vertices": len(mesh.vertices),
                "polygons": len(mesh.polygons),
                "attributes": attributes,
            }
        )
        materials.update(m.name for m in mesh.materials if m is not None)
    out["materials"] = [base_colour_link(bpy.data.materials[m]) for m in sorted(materials)]
    out["images"] = [
        {"name": i.name, "size": list(i.size), "colour_space": i.colorspace_settings.name}
        for i in bpy.data.images
    ]
    return out


def main():
    args = sys.argv[1:]
    fixed = "--fix-2658" in args and fix_2658()
    unused = False
    for arg in args:
        if arg == "--unused":
            unused = True
        if arg.startswith("--"):
            continue
        line = report(arg, unused)
        line["unused"] = unused
        line["blender"] = bpy.app.version_string
        line["fixed_2658"] = fixed
        print("GABORNORM_BLENDER " + json.dumps(line), flush=True)


main()

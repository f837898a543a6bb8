#!/usr/bin/env python3
"""Blender's Gabor Texture against gabornorm, on the same plane, size and wavelength.

Renders a 2x2 plane seen from the top at SIZE^2 with Blender 5.0's Gabor Texture (Cycles on
the CPU, 1 sample, an emission shader: no lighting) and with `gabornorm render
meshes/plane.obj --camera top --unlit --16bit --backend cpu` at the same wavelength and the
same expected impulses per kernel (Blender's 8 per cell, its kernel one cell wide: about 25).
Prints both times (Blender's render call; gabornorm's whole process, normalization
included), their ratio, and the local-contrast CV of both images (the std of the noise over
a Gaussian window whose std is 2 wavelengths, over its mean, as tests/convergence.rs measures
it: Blender's noise is not normalized).

Installs nothing: it needs `bpy` (`pip install bpy==5.0.1`, Python 3.11) and numpy, and a
release build of gabornorm (`cargo build --release`). Not part of CI.

    python3 scripts/blender_bench.py [--size 512] [--wavelength 17] [--frequencies 2,4,8]
        [--runs 3] [--window 2] [-L 1] [--gabornorm target/release/gabornorm] [--keep DIR]
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
IMPULSES_PER_CELL = 8  # Blender's Gabor Texture (intern/cycles/kernel/svm/gabor.h)


def local_contrast_cv(image, window_px):
    """CV of the local std over a Gaussian window of std `window_px`, interior pixels (the
    measure of tests/convergence.rs)."""
    import numpy as np

    noise = image - image.mean()
    sigma = window_px
    r = int(3 * sigma)
    x = np.arange(-r, r + 1)
    g = np.exp(-(x**2) / (2 * sigma**2))
    g /= g.sum()

    def blur(m):
        m = np.apply_along_axis(lambda v: np.convolve(v, g, mode="same"), 0, m)
        return np.apply_along_axis(lambda v: np.convolve(v, g, mode="same"), 1, m)

    local = np.sqrt(blur(noise * noise))[r:-r, r:-r]
    return float(local.std() / local.mean())


def read_png16(path):
    import numpy as np
    import bpy

    image = bpy.data.images.load(path)
    w, h = image.size
    pixels = np.array(image.pixels[:], dtype=np.float64).reshape(h, w, image.channels)
    bpy.data.images.remove(image)
    return pixels[:, :, 0]


def blender_scene(size, cycles_per_unit, frequency):
    """A 2x2 plane under an orthographic camera, its material Blender's Gabor Texture with
    `frequency` (cycles per cell) and the scale that gives `cycles_per_unit`."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 1
    scene.cycles.use_denoising = False
    scene.cycles.pixel_filter_type = "BOX"
    scene.cycles.filter_width = 1.0
    scene.render.resolution_x = size
    scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_depth = "16"
    scene.render.image_settings.color_mode = "BW"
    scene.view_settings.view_transform = "Standard"
    scene.display_settings.display_device = "sRGB"
    bpy.ops.mesh.primitive_plane_add(size=2.0)
    plane = bpy.context.object
    material = bpy.data.materials.new("gabor")
    if not material.use_nodes:  # always on in Blender 5 (the setter is deprecated)
        material.use_nodes = True
    nodes = material.node_tree.nodes
    nodes.clear()
    gabor = nodes.new("ShaderNodeTexGabor")
    gabor.gabor_type = "2D"
    gabor.inputs["Scale"].default_value = cycles_per_unit / frequency
    gabor.inputs["Frequency"].default_value = frequency
    emission = nodes.new("ShaderNodeEmission")
    output = nodes.new("ShaderNodeOutputMaterial")
    coordinates = nodes.new("ShaderNodeTexCoord")
    links = material.node_tree.links
    # Object coordinates, as gabornorm's world units (the default, Generated, spans 0..1
    # over the plane's 2 units).
    links.new(coordinates.outputs["Object"], gabor.inputs["Vector"])
    links.new(gabor.outputs["Value"], emission.inputs["Color"])
    links.new(emission.outputs["Emission"], output.inputs["Surface"])
    plane.data.materials.append(material)
    bpy.ops.object.camera_add(location=(0.0, 0.0, 5.0))
    camera = bpy.context.object
    camera.data.type = "ORTHO"
    camera.data.ortho_scale = 2.0
    scene.camera = camera
    return scene


def time_blender(size, cycles_per_unit, frequency, runs, out):
    import bpy

    scene = blender_scene(size, cycles_per_unit, frequency)
    scene.render.filepath = out
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times), read_png16(out)


def time_gabornorm(binary, size, cycles_per_unit, impulses, runs, out, stationarity):
    args = [
        binary, "render", os.path.join(ROOT, "meshes/plane.obj"), "--camera", "top",
        "--size", str(size), "--unlit", "--16bit", "--backend", "cpu",
        "--frequency", f"{cycles_per_unit}", "--impulses", f"{impulses}", "-o", out,
    ]
    if stationarity is not None:
        args += ["-L", f"{stationarity}"]
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times), read_png16(out)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--wavelength", type=float, default=17.0, help="in pixels")
    parser.add_argument("--frequencies", default="2,4,8", help="Blender's Frequency input")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--window", type=float, default=2.0,
                        help="the CV's Gaussian window (its std), in wavelengths")
    parser.add_argument("-L", dest="stationarity", type=float,
                        help="gabornorm's -L (default: its own)")
    parser.add_argument("--gabornorm", default=os.path.join(ROOT, "target/release/gabornorm"))
    parser.add_argument("--keep", help="a folder to keep the images in (default: a temporary one)")
    args = parser.parse_args()
    try:
        import bpy  # noqa: F401
        import numpy  # noqa: F401
    except ImportError as e:
        sys.exit(f"blender_bench: {e}: install Blender as a module, `pip install bpy==5.0.1`")
    if not os.path.exists(args.gabornorm):
        sys.exit(f"blender_bench: no {args.gabornorm}: run `cargo build --release` first")
    # The plane is 2 units across the image.
    cycles_per_unit = args.size / 2.0 / args.wavelength
    window = args.window * args.wavelength
    impulses = round(IMPULSES_PER_CELL * 3.141592653589793)
    print(f"plane 2x2 from the top at {args.size}^2, wavelength {args.wavelength} px "
          f"({cycles_per_unit:.3f} cycles/unit), {impulses} impulses per kernel, "
          f"{os.cpu_count()} cores, medians of {args.runs}")
    with tempfile.TemporaryDirectory() as scratch:
        tmp = args.keep or scratch
        os.makedirs(tmp, exist_ok=True)
        ours, ours_image = time_gabornorm(
            args.gabornorm, args.size, cycles_per_unit, impulses, args.runs,
            os.path.join(tmp, "gabornorm.png"), args.stationarity)
        ours_cv = local_contrast_cv(ours_image, window)
        print(f"gabornorm (whole process, 5 normalization passes, -L "
              f"{args.stationarity or 'default'}): {ours:.3f} s, local-contrast CV {ours_cv:.3f} "
              f"over a window of {args.window:g} wavelengths")
        print("| Blender Frequency | Blender render call | gabornorm process | ratio | "
              "CV Blender | CV gabornorm |")
        print("|---|---|---|---|---|---|")
        for frequency in [float(f) for f in args.frequencies.split(",")]:
            theirs, image = time_blender(
                args.size, cycles_per_unit, frequency, args.runs,
                os.path.join(tmp, f"blender_{frequency}.png"))
            print(f"| {frequency:g} | {theirs:.3f} s | {ours:.3f} s | {theirs / ours:.2f}x | "
                  f"{local_contrast_cv(image, window):.3f} | {ours_cv:.3f} |")


if __name__ == "__main__":
    main()

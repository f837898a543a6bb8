//! `gabornorm bake` and `gabornorm::bake`: the baked GLB reads back to the same triangles,
//! positions and per-vertex contrast; its texture is the procedural noise; a render of the
//! baked model agrees with the procedural render and keeps the plane's stationarity; every
//! file written here passes the Khronos glTF-Validator.
//!
//! The validator test installs the npm package `gltf-validator` (pinned) under the target
//! folder on first use and runs it with node; it FAILS when node or npm is missing, unless
//! `GABORNORM_SKIP_VALIDATOR=1`, which skips it loudly.
//!
//! The Blender test imports bakes with Blender 5.0 as a Python module (pip's `bpy==5.0.1`,
//! Python 3.11): the Python of `GABORNORM_BLENDER_PYTHON`, else `python3` or `python3.11`,
//! whichever imports `bpy`; it FAILS when none does, unless `GABORNORM_SKIP_BLENDER_TESTS=1`,
//! which skips it loudly.

mod common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

use common::{PLANE_SIDE, gabornorm, plane_job, root, scratch};
use gabornorm::analysis::contrast_cv;
use gabornorm::bake::texture::{TexelLook, TextureContent, bake_over};
use gabornorm::bake::{BakeSettings, bake, read_baked, render_textured};
use gabornorm::lut::Lut;
use gabornorm::mesh::{Mesh, generate};
use gabornorm::pipeline::{JobSettings, PreparedMesh, prepare};
use gabornorm::shading::{Normalization, lut_coordinate};
use glam::{Vec2, Vec3};

const VALIDATOR: &str = "gltf-validator@2.0.0-dev.3.10";
const SKIP_VAR: &str = "GABORNORM_SKIP_VALIDATOR";
const BLENDER_SKIP_VAR: &str = "GABORNORM_SKIP_BLENDER_TESTS";
const BLENDER_PYTHON_VAR: &str = "GABORNORM_BLENDER_PYTHON";

fn settings(texture: Option<u32>) -> BakeSettings {
    BakeSettings {
        texture,
        name: "test".into(),
        atlas: Default::default(),
        ..Default::default()
    }
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// The boot without a texture (the contrast alone) and with one (an automatic atlas: seam
/// vertices duplicated), and the plane with its own UVs, read back: the same triangles,
/// positions within f32 rounding of the local frame, texture coordinates, contrast values
/// and texture.
#[test]
fn baked_files_read_back_to_the_same_mesh_contrast_and_texture() {
    let dir = scratch("bake-round-trip");
    let boot_job = gabornorm_cli::demo::demo_scenes(64, 1).remove(0).job;
    let boot = prepare(
        Mesh::load(&root().join("meshes/boot.obj")).unwrap(),
        &boot_job,
    )
    .unwrap();
    let plane_job = JobSettings::default();
    let plane = prepare(generate::plane(1.0, 32), &plane_job).unwrap();
    for (name, prepared, job, texture) in [
        ("boot.glb", &boot, &boot_job, None),
        ("boot_atlas.glb", &boot, &boot_job, Some(512)),
        ("plane.glb", &plane, &plane_job, Some(128)),
    ] {
        let baked = bake(prepared, job, &settings(texture)).unwrap();
        let path = write(&dir, name, &baked.glb);
        let loaded = Mesh::load(&path).unwrap();
        let mesh = &prepared.shaded.mesh;
        let contrast = prepared.shaded.vertex_contrast.as_deref().unwrap();
        // What the file should hold: the mesh, re-indexed by a generated layout.
        let identity: Vec<u32> = (0..mesh.positions.len() as u32).collect();
        let (xref, triangles) = match &baked.layout {
            Some(layout) => (&layout.xref, &layout.triangles),
            None => (&identity, &mesh.triangles),
        };
        assert_eq!(&loaded.triangles, triangles, "{name}");
        assert_eq!(
            baked.layout.as_ref().is_some_and(|l| l.generated.is_some()),
            name == "boot_atlas.glb"
        );
        let world = loaded.world_positions();
        let frame = prepared.frame;
        assert_eq!(world.len(), xref.len(), "{name}");
        let worst = world
            .iter()
            .zip(xref)
            .map(|(w, &i)| {
                (w.as_dvec3() - frame.to_world(mesh.positions[i as usize])).length() / frame.scale
            })
            .fold(0.0, f64::max);
        println!(
            "{name}: {} vertices, largest position error {worst:.2e} of the diagonal",
            world.len()
        );
        assert!(worst < 1e-6, "{name}: {worst}");
        // TEXCOORD_0 is the source's coordinates (the boot's OBJ has some, invalid as a
        // layout); the baked texture reads the layout's, TEXCOORD_1 next to them.
        let file = read_baked(&path).unwrap();
        let off_by = |a: &[Vec2], b: &mut dyn Iterator<Item = Vec2>| {
            a.iter()
                .zip(b)
                .map(|(a, b)| (*a - b).abs().max_element())
                .fold(0.0, f32::max)
        };
        assert_eq!(loaded.uvs.is_some(), mesh.uvs.is_some(), "{name}");
        if let (Some(read), Some(source)) = (&loaded.uvs, &mesh.uvs) {
            let worst = off_by(read, &mut xref.iter().map(|&i| source[i as usize]));
            assert!(worst < 1e-6, "{name}: source coordinates off by {worst}");
        }
        assert_eq!(file.uvs.is_some(), texture.is_some(), "{name}");
        if let (Some(read), Some(layout)) = (&file.uvs, &baked.layout) {
            let worst = off_by(read, &mut layout.uvs.iter().copied());
            assert!(worst < 1e-6, "{name}: texture coordinates off by {worst}");
        }
        let expected: Vec<f32> = xref.iter().map(|&i| contrast[i as usize]).collect();
        assert_eq!(file.contrast, expected, "{name}: _CONTRAST");
        match (&file.texture, &baked.texture) {
            (Some(read), Some(written)) => assert!(read.rgb == written.rgb, "{name}: texture"),
            (None, None) => {}
            _ => panic!("{name}: texture presence differs"),
        }
    }
}

/// The 16-bit gray texture holds the LUT coordinate of the normalized noise: read back
/// bit for bit, and its 8 most significant bits are the gray LUT's texture.
#[test]
fn the_gray16_texture_is_the_lut_coordinate() {
    let dir = scratch("bake-gray16");
    let job = JobSettings::default();
    let prepared = prepare(generate::plane(1.0, 32), &job).unwrap();
    let mut gray = settings(Some(256));
    gray.content = gabornorm::bake::texture::TextureContent::UnitGray16;
    let baked = bake(&prepared, &job, &gray).unwrap();
    let path = write(&dir, "plane16.glb", &baked.glb);
    let read = read_baked(&path).unwrap().texture.unwrap();
    let written = baked.texture.unwrap();
    assert!(read.gray16.is_some() && read.gray16 == written.gray16);
    let lut = bake(&prepared, &job, &settings(Some(256)))
        .unwrap()
        .texture
        .unwrap();
    let worst = written
        .gray16
        .unwrap()
        .iter()
        .zip(&lut.rgb)
        .map(|(g, c)| (*g as f32 / 65535.0 * 255.0 - c[0] as f32).abs())
        .fold(0.0, f32::max);
    assert!(worst <= 0.5 + 1e-3, "16-bit vs 8-bit gray: {worst}");
}

/// Texels sampled at surface points (bilinear, where all four texels lie inside the
/// layout, away from the gutters) against the procedural noise there, gray LUT.
#[test]
fn the_baked_texture_is_the_procedural_noise() {
    let job = JobSettings::default();
    let prepared = prepare(generate::plane(1.0, 32), &job).unwrap();
    let baked = bake(&prepared, &job, &settings(Some(512))).unwrap();
    let texture = baked.texture.as_ref().unwrap();
    let shaded = &prepared.shaded;
    let mesh = &shaded.mesh;
    let uvs = mesh.uvs.as_ref().unwrap();
    let lut = Lut::gray();
    let mut evaluator = shaded.evaluators();
    let n = texture.size as usize;
    let mut errors = Vec::new();
    let mut state = 12345u64;
    let mut random = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    while errors.len() < 4000 {
        let t = (random() * mesh.triangles.len() as f32) as usize % mesh.triangles.len();
        let (mut u, mut v) = (random(), random());
        if u + v > 1.0 {
            (u, v) = (1.0 - u, 1.0 - v);
        }
        let w = Vec3::new(1.0 - u - v, u, v);
        let tri = mesh.triangles[t];
        let [a, b, c] = tri.map(|i| i as usize);
        let uv: Vec2 = w.x * uvs[a] + w.y * uvs[b] + w.z * uvs[c];
        let p = gabornorm::bake::texture::texel_position(uv, texture.size) - 0.5;
        let (x, y) = (p.x.floor() as isize, p.y.floor() as isize);
        let inside = [(0, 0), (1, 0), (0, 1), (1, 1)].iter().all(|(dx, dy)| {
            let (x, y) = (x + dx, y + dy);
            x >= 0
                && y >= 0
                && (x as usize) < n
                && (y as usize) < n
                && texture.inside[y as usize * n + x as usize]
        });
        if !inside {
            continue;
        }
        let hit = gabornorm::render::SurfaceHit {
            position: w.x * mesh.positions[a] + w.y * mesh.positions[b] + w.z * mesh.positions[c],
            normal: (w.x * mesh.normals[a] + w.y * mesh.normals[b] + w.z * mesh.normals[c])
                .normalize(),
            geometric_normal: Vec3::Y,
            triangle: t as u32,
            vertices: tri,
            barycentric: w,
            view_dir: Vec3::Y,
            distance: 0.0,
            footprint: Default::default(),
        };
        let unit = shaded.unit_value(&mut evaluator, &hit, Normalization::Vertex, &job.tone);
        let expected = lut.sample(lut_coordinate(unit, job.tone.target_contrast)).x;
        errors.push((texture.sample(uv).x - expected).abs() * 255.0);
    }
    errors.sort_by(f32::total_cmp);
    let mean = errors.iter().sum::<f32>() / errors.len() as f32;
    let p99 = errors[errors.len() * 99 / 100];
    println!(
        "baked vs procedural, 8-bit units: mean {mean:.2}, p99 {p99:.2}, max {:.2}",
        errors[errors.len() - 1]
    );
    assert!(mean < 1.0 && p99 < 4.0, "mean {mean}, p99 {p99}");
}

/// The procedural CPU render and the CPU render of the baked model (read back from the
/// file, texture sampled bilinearly), same view: the plane with its own UVs from the top,
/// and the boot, which has none (an automatic atlas), in the demo's orbit view, and Kenney's
/// alien, written back as its six nodes with its materials (the atlas in TEXCOORD_1, next to
/// its own overlapping coordinates). Gray LUT:
/// the leather LUT's hard step turns texture-interpolation errors of 1/255 into full steps.
#[test]
fn a_render_of_the_baked_model_agrees_with_the_procedural_render() {
    let dir = scratch("bake-render");
    let mut job = gabornorm_cli::demo::demo_scenes(192, 2).remove(0).job;
    job.lut = Lut::gray();
    let mut top = job.clone();
    top.camera = gabornorm::render::CameraSpec::Top;
    let plane = prepare(generate::plane(1.0, 32), &top).unwrap();
    let boot = prepare(Mesh::load(&root().join("meshes/boot.obj")).unwrap(), &job).unwrap();
    let (alien, alien_source) = Mesh::load_with_scene(
        &root().join("tests/data/gltf/kenney_alien.glb"),
        &Default::default(),
    )
    .unwrap();
    let alien = prepare(alien, &job).unwrap();
    let mut with_source = settings(Some(2048));
    with_source.source = alien_source.map(std::sync::Arc::new);
    for (name, prepared, job, limit, settings) in [
        ("plane", &plane, &top, 0.01, settings(Some(2048))),
        ("boot", &boot, &job, 0.02, settings(Some(2048))),
        ("alien", &alien, &job, 0.02, with_source),
    ] {
        let baked = bake(prepared, job, &settings).unwrap();
        let path = write(&dir, &format!("{name}.glb"), &baked.glb);
        let textured = render_textured(&read_baked(&path).unwrap(), job).unwrap();
        let procedural = prepared.render_rgb(job, Normalization::Vertex);
        let raw = prepared.render_rgb(job, Normalization::None);
        let (report, _) = gabornorm::diff::diff_images(&procedural, &textured).unwrap();
        let (apart, _) = gabornorm::diff::diff_images(&raw, &textured).unwrap();
        let fg =
            |r: &gabornorm::diff::DiffReport| r.foreground.map_or(r.flip_mean, |f| f.flip_mean);
        println!(
            "{name}: baked vs procedural {report}; baked vs raw FLIP {:.4} (foreground {:.4})",
            apart.flip_mean,
            fg(&apart)
        );
        gabornorm::image_io::write_rgb8(dir.join(format!("{name}_textured.png")), &textured)
            .unwrap();
        gabornorm::image_io::write_rgb8(dir.join(format!("{name}_procedural.png")), &procedural)
            .unwrap();
        assert!(fg(&report) < limit, "{name}: FLIP {}", fg(&report));
        assert!(
            fg(&apart) > 2.0 * fg(&report),
            "{name}: raw is as close: {}",
            fg(&apart)
        );
    }
}

/// The plane's stationarity measure on the render of the baked plane: the baked noise is
/// as stationary as the procedural one.
#[test]
fn stationarity_survives_baking() {
    let job = plane_job(1, JobSettings::default().iterations);
    let prepared: PreparedMesh = prepare(generate::plane(1.0, 128), &job).unwrap();
    let l_px = prepared.contrast.stationarity * prepared.frame.scale as f32 * PLANE_SIDE as f32;
    let baked = bake(&prepared, &job, &settings(Some(1024))).unwrap();
    let texture = baked.texture.as_ref().unwrap();
    let mesh = &prepared.shaded.mesh;
    let uvs = mesh.uvs.as_ref().unwrap();
    let scene = gabornorm::render::Scene::new(mesh);
    let camera = prepared.camera(&job);
    let contrast = job.tone.target_contrast;
    // The gray LUT's coordinate back to the unit value.
    let baked_field = gabornorm::render::render_scalar_with(
        &scene,
        &camera,
        job.render.width,
        job.render.height,
        || (),
        |_, hit| {
            let [a, b, c] = hit.vertices.map(|i| uvs[i as usize]);
            let w = hit.barycentric;
            (texture.sample(w.x * a + w.y * b + w.z * c).x - 0.5) / contrast
        },
    );
    let raw = contrast_cv(
        &prepared.render_unit_field(&job, Normalization::None).field,
        l_px,
    );
    let procedural = contrast_cv(
        &prepared
            .render_unit_field(&job, Normalization::Vertex)
            .field,
        l_px,
    );
    let baked_cv = contrast_cv(&baked_field.field, l_px);
    println!(
        "contrast CV: raw {raw:.3}, procedural {procedural:.3}, baked {baked_cv:.3} ({:.2} x raw)",
        baked_cv / raw
    );
    assert!(baked_cv <= 0.25 * raw, "baked {baked_cv} > raw {raw} / 4");
    assert!(
        (baked_cv - procedural).abs() < 0.2 * procedural,
        "baked {baked_cv} vs {procedural}"
    );
}

/// The validator's folder under the target directory, installed on first use.
fn validator() -> Option<PathBuf> {
    if common::skipped(SKIP_VAR, "the glTF validator") {
        return None;
    }
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gltf-validator");
    // One install at a time: several tests validate.
    static INSTALL: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _installing = INSTALL.lock().unwrap_or_else(|e| e.into_inner());
    if !dir.join("node_modules/gltf-validator").is_dir() {
        std::fs::create_dir_all(&dir).unwrap();
        let status = Command::new("npm")
            .args([
                "install",
                "--no-save",
                "--no-audit",
                "--no-fund",
                "--prefix",
            ])
            .arg(&dir)
            .arg(VALIDATOR)
            .status()
            .unwrap_or_else(|e| panic!("npm: {e} (install node and npm, or set {SKIP_VAR}=1)"));
        assert!(
            status.success(),
            "npm install {VALIDATOR} failed (or set {SKIP_VAR}=1)"
        );
    }
    Some(dir)
}

/// Runs `tests/bake/validate.js` on `arguments` (files, `--allow=`, `--source`), asserting
/// that it passes; returns its report, one JSON line per file.
fn validate(validator: &Path, arguments: &[String]) -> String {
    let output = Command::new("node")
        .env("NODE_PATH", validator.join("node_modules"))
        .arg(common::app_root().join("tests/bake/validate.js"))
        .args(arguments)
        .output()
        .unwrap_or_else(|e| panic!("node: {e} (or set {SKIP_VAR}=1)"));
    let report = String::from_utf8_lossy(&output.stdout).into_owned();
    println!("{report}{}", String::from_utf8_lossy(&output.stderr));
    assert!(output.status.success(), "validator: {report}");
    report
}

/// Every kind of file `bake` writes (OBJ and glTF in, with and without a texture, the
/// mesh's own layout and a generated atlas, a subdivided mesh, node hierarchies with
/// transforms, several meshes, materials and primitives, an instanced mesh, vertex colours
/// (as the contrast map, written as `_CONTRAST_MAP`), a skinned mesh, source images) passes the Khronos glTF-Validator with no error and no
/// warning, but one: the shoe's material has a normal map and the shoe no TANGENT
/// attribute, so the validator warns MESH_PRIMITIVE_GENERATED_TANGENT_SPACE, as it does for
/// the source file itself (checked here); writing tangents is not the bake's job.
#[test]
fn baked_files_pass_the_khronos_validator() {
    let Some(validator) = validator() else { return };
    let dir = scratch("bake-validator");
    const TANGENTS: &str = "MESH_PRIMITIVE_GENERATED_TANGENT_SPACE";
    let shoe = "tests/data/real/shoe_gltf/MaterialsVariantsShoe.gltf";
    let mut arguments = vec![
        "--source".to_string(),
        root().join(shoe).display().to_string(),
    ];
    let mut files = 0;
    for (mesh, args, allowed) in [
        (
            "meshes/boot.obj",
            vec!["--psd", "hexa", "--lut", "boot"],
            None,
        ),
        (
            "meshes/hat.obj",
            vec!["--texture", "512", "--lut", "hat"],
            None,
        ),
        (
            "meshes/sphere.obj",
            vec!["--texture", "256", "--content", "gray16"],
            None,
        ),
        (
            "meshes/plane.obj",
            vec!["--texture", "256", "--atlas", "never"],
            None,
        ),
        (shoe, vec!["--texture", "128", "-L", "1"], Some(TANGENTS)),
        ("tests/data/gltf/box.glb", vec![], None),
        (
            "tests/data/gltf/kenney_alien.glb",
            vec!["--texture", "256"],
            None,
        ),
        (
            "tests/data/gltf/box_vertex_colors.glb",
            vec!["--texture", "128", "--contrast-map", "attribute:COLOR_0"],
            None,
        ),
        ("tests/data/gltf/fox.glb", vec!["--texture", "128"], None),
        (
            "tests/data/gltf/simple_meshes_embedded.gltf",
            vec!["--texture", "64"],
            None,
        ),
        ("tests/data/gltf/two_cubes.glb", vec![], None),
    ] {
        let out = dir.join(format!(
            "{}.glb",
            Path::new(mesh).file_stem().unwrap().to_string_lossy()
        ));
        let mesh = root().join(mesh);
        let mut all = vec!["bake", mesh.to_str().unwrap(), "-o", out.to_str().unwrap()];
        all.extend(args);
        let (status, stdout, stderr) = gabornorm(&all);
        assert!(status.success(), "bake {all:?}: {stdout}{stderr}");
        if let Some(code) = allowed {
            arguments.push(format!("--allow={code}"));
        }
        arguments.push(out.display().to_string());
        files += 1;
    }
    let report = validate(&validator, &arguments);
    assert_eq!(report.lines().count(), files + 1);
    let source = report.lines().next().unwrap();
    assert!(
        source.contains(TANGENTS),
        "the source shoe has the tangent warning itself: {source}"
    );
}

/// Every vertex of every primitive of a GLB with the float attribute `semantic`: its
/// POSITION (the node's own space) and its value, read with the `gltf` crate.
fn float_attribute(path: &Path, semantic: &gltf::Semantic) -> Vec<([f32; 3], Vec<f32>)> {
    let gltf = gltf::Gltf::open(path).unwrap();
    let blob = gltf.blob.as_deref().unwrap();
    let mut pairs = Vec::new();
    for primitive in gltf.meshes().flat_map(|m| m.primitives()) {
        let Some(accessor) = primitive.get(semantic) else {
            continue;
        };
        assert_eq!(accessor.data_type(), gltf::accessor::DataType::F32);
        let view = accessor.view().unwrap();
        let n = accessor.dimensions().multiplicity();
        let stride = view.stride().unwrap_or(4 * n);
        let data = &blob[view.offset() + accessor.offset()..];
        let positions = primitive.reader(|_| Some(blob)).read_positions().unwrap();
        for (i, position) in positions.enumerate() {
            let value = (0..n)
                .map(|k| {
                    let at = i * stride + 4 * k;
                    f32::from_le_bytes(data[at..at + 4].try_into().unwrap())
                })
                .collect();
            pairs.push((position, value));
        }
    }
    pairs
}

/// A source's vertex colours do not tint the baked texture: glTF viewers (three.js,
/// Blender) multiply COLOR_0 into the base colour, so a bake with a texture writes the
/// box's COLOR_0 as `_SOURCE_COLOR_0` (the same values at the same vertices), says so on
/// stderr, and passes the validator; a bake without a texture keeps COLOR_0.
#[test]
fn vertex_colours_do_not_tint_the_baked_texture() {
    let dir = scratch("bake-vertex-colours");
    let source = root().join("tests/data/gltf/box_vertex_colors.glb");
    let colour = gltf::Semantic::Colors(0);
    let renamed = gltf::Semantic::Extras("SOURCE_COLOR_0".into());
    let mut expected = float_attribute(&source, &colour);
    assert_eq!(expected.len(), 24, "the box's COLOR_0");
    let sorted = |pairs: &mut Vec<([f32; 3], Vec<f32>)>| {
        pairs.sort_by(|a, b| format!("{a:?}").cmp(&format!("{b:?}")));
        pairs.dedup();
    };
    sorted(&mut expected);
    let bake = |name: &str, args: &[&str]| {
        let out = dir.join(name);
        let mut all = vec![
            "bake",
            source.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--no-subdivide",
        ];
        all.extend(args);
        let (status, stdout, stderr) = gabornorm(&all);
        assert!(status.success(), "bake {all:?}: {stdout}{stderr}");
        (out, stderr)
    };
    let (textured, stderr) = bake("textured.glb", &["--texture", "128"]);
    println!("{stderr}");
    assert!(
        stderr.contains("COLOR_0") && stderr.contains("_SOURCE_COLOR_0"),
        "the rename is said: {stderr}"
    );
    assert!(
        float_attribute(&textured, &colour).is_empty(),
        "no primitive has COLOR_0"
    );
    let mut kept = float_attribute(&textured, &renamed);
    let vertices = kept.len();
    sorted(&mut kept);
    assert_eq!(kept, expected, "_SOURCE_COLOR_0 holds the source's colours");
    let (plain, stderr) = bake("contrast_only.glb", &[]);
    assert!(!stderr.contains("_SOURCE_COLOR"), "{stderr}");
    let mut plain_colours = float_attribute(&plain, &colour);
    assert!(float_attribute(&plain, &renamed).is_empty());
    sorted(&mut plain_colours);
    assert_eq!(plain_colours, expected, "without a texture COLOR_0 stays");
    println!(
        "{vertices} vertices with _SOURCE_COLOR_0 ({} distinct)",
        kept.len()
    );
    let Some(validator) = validator() else { return };
    validate(&validator, &[textured.display().to_string()]);
}

/// `--content gray16` is data, not colour: glTF reads a baseColorTexture as sRGB, so the
/// gray texture is named from the materials' `extras.gabornorm.noise_texture` (linear
/// data) and the base colour stays the source's (the box: its factor, its COLOR_0) or a
/// neutral PBR material's (the sphere); `read_baked` finds it there, and both files pass
/// the validator.
#[test]
fn a_gray16_texture_is_marked_as_data_not_base_colour() {
    let dir = scratch("bake-gray16-data");
    let mut files = Vec::new();
    for mesh in ["meshes/sphere.obj", "tests/data/gltf/box_vertex_colors.glb"] {
        let source = root().join(mesh);
        let out = dir.join(format!(
            "{}.glb",
            Path::new(mesh).file_stem().unwrap().to_string_lossy()
        ));
        let (status, stdout, stderr) = gabornorm(&[
            "bake",
            source.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--texture",
            "128",
            "--content",
            "gray16",
        ]);
        assert!(status.success(), "{stdout}{stderr}");
        assert!(!stderr.contains("_SOURCE_COLOR"), "{stderr}");
        let bytes = std::fs::read(&out).unwrap();
        let gltf = gltf::Gltf::from_slice(&bytes).unwrap();
        let blob = gltf.blob.as_deref().unwrap();
        let used: std::collections::BTreeSet<usize> = gltf
            .meshes()
            .flat_map(|m| m.primitives())
            .map(|p| p.material().index().expect("a material"))
            .collect();
        for m in gltf
            .materials()
            .filter(|m| used.contains(&m.index().unwrap()))
        {
            let extras: serde_json::Value =
                serde_json::from_str(m.extras().as_ref().unwrap().get()).unwrap();
            let note = &extras["gabornorm"]["noise_texture"];
            println!("{mesh}: material {:?}: {note}", m.name());
            assert!(
                note["colour_space"]
                    .as_str()
                    .is_some_and(|c| c.starts_with("linear data")),
                "{note}"
            );
            let texture = gltf
                .textures()
                .nth(note["index"].as_u64().unwrap() as usize)
                .unwrap();
            let gltf::image::Source::View { view, mime_type } = texture.source().source() else {
                panic!("not embedded");
            };
            assert_eq!(mime_type, "image/png");
            let png = &blob[view.offset()..view.offset() + view.length()];
            let image = image::load_from_memory(png).unwrap();
            assert!(
                matches!(image, image::DynamicImage::ImageLuma16(_)),
                "16-bit gray"
            );
            let pbr = m.pbr_metallic_roughness();
            assert!(
                pbr.base_color_texture().is_none(),
                "{mesh}: the gray data is not the base colour"
            );
            if mesh.ends_with(".glb") {
                // The source's material as it was.
                assert_eq!(pbr.base_color_factor()[0], 0.8);
                assert_eq!(pbr.metallic_factor(), 0.1);
            } else {
                assert_eq!(pbr.base_color_factor(), [1.0; 4]);
                assert_eq!(pbr.metallic_factor(), 0.0);
            }
        }
        if mesh.ends_with(".glb") {
            let colours = float_attribute(&out, &gltf::Semantic::Colors(0));
            assert!(!colours.is_empty(), "the base colour's COLOR_0 stays");
        }
        let read = read_baked(&out).unwrap();
        assert!(read.texture.is_some_and(|t| t.gray16.is_some()) && read.uvs.is_some());
        files.push(out.display().to_string());
    }
    let Some(validator) = validator() else { return };
    validate(&validator, &files);
}

/// A Python that imports `bpy` (Blender as a module): `$GABORNORM_BLENDER_PYTHON`, else the
/// first of `python3`, `python3.11` that does. `None`, said on stderr, when the Blender
/// tests are skipped; panics, failing the test, when no Python imports `bpy`.
fn blender_python() -> Option<String> {
    if common::skipped(BLENDER_SKIP_VAR, "the Blender import test") {
        return None;
    }
    let candidates: Vec<String> = match std::env::var(BLENDER_PYTHON_VAR) {
        Ok(python) if !python.is_empty() => vec![python],
        _ => vec!["python3".into(), "python3.11".into()],
    };
    let imports_bpy = |python: &String| {
        Command::new(python)
            .args(["-c", "import bpy"])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    match candidates.iter().find(|p| imports_bpy(p)) {
        Some(python) => Some(python.clone()),
        None => panic!(
            "no Python here imports bpy (tried {candidates:?}): install Blender as a module \
             with `python3.11 -m pip install bpy==5.0.1` (it needs Python 3.11), name that \
             Python in {BLENDER_PYTHON_VAR}, or set {BLENDER_SKIP_VAR}=1 to skip"
        ),
    }
}

/// Blender imports the bake (`bpy` 5.0.1, headless, through `tests/bake/blender_import.py`):
/// the box with vertex colours and Kenney's alien (six meshes, five materials, the atlas in
/// TEXCOORD_1), with textures. Every mesh object keeps `_CONTRAST` as a float point
/// attribute under that name, one value per vertex, with the file's range and mean; every
/// material's Principled BSDF takes its Base Color straight from an Image Texture node that
/// holds the baked image (the box's COLOR_0, renamed `_SOURCE_COLOR_0`, is not multiplied
/// in: with COLOR_0 Blender puts a Mix node there). A gray16 bake of the box, imported with
/// "Import Unused Materials & Images", loads the gray image, which no Base Color reads (the
/// box's own colours stay). Blender 5.0 and 5.1's importer fails at
/// random on several custom attributes of different sizes (glTF-Blender-IO issue 2658,
/// fixed for 5.2); the script applies that fix when the importer has the bug, and the test
/// says so.
#[test]
fn blender_imports_the_bake() {
    let Some(python) = blender_python() else {
        return;
    };
    let dir = scratch("bake-blender");
    let mut files = Vec::new();
    for (mesh, side, content) in [
        ("tests/data/gltf/box_vertex_colors.glb", 128, "lut"),
        ("tests/data/gltf/kenney_alien.glb", 256, "lut"),
        ("tests/data/gltf/box_vertex_colors.glb", 64, "gray16"),
    ] {
        let source = root().join(mesh);
        let stem = Path::new(mesh).file_stem().unwrap().to_string_lossy();
        let out = dir.join(format!("{stem}_{content}.glb"));
        let side_arg = side.to_string();
        let (status, stdout, stderr) = gabornorm(&[
            "bake",
            source.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--texture",
            &side_arg,
            "--content",
            content,
        ]);
        assert!(status.success(), "{stdout}{stderr}");
        files.push((out, side));
    }
    let gray16 = files.len() - 1;
    let output = Command::new(&python)
        .arg(common::app_root().join("tests/bake/blender_import.py"))
        .arg("--fix-2658")
        .args(files[..gray16].iter().map(|(f, _)| f))
        .arg("--unused")
        .arg(&files[gray16].0)
        .output()
        .unwrap_or_else(|e| panic!("{python}: {e}"));
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{python} blender_import.py: {stdout}{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let reports: Vec<serde_json::Value> = stdout
        .lines()
        .filter_map(|l| l.strip_prefix("GABORNORM_BLENDER "))
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(reports.len(), files.len(), "{stdout}");
    let blender = reports[0]["blender"].as_str().unwrap_or("?");
    if reports[0]["fixed_2658"] == true {
        let _ = writeln!(
            std::io::stderr(),
            "NOTE: Blender {blender}'s glTF importer has glTF-Blender-IO#2658 (several custom \
             attributes fail at random); the test applied its fix"
        );
    }
    for (k, (report, (path, side))) in reports.iter().zip(&files).enumerate() {
        let name = path.file_name().unwrap().to_string_lossy();
        assert_eq!(
            report["result"],
            serde_json::json!(["FINISHED"]),
            "{name}: {report}"
        );
        let file = read_baked(path).unwrap();
        let meshes = report["meshes"].as_array().unwrap();
        let (mut vertices, mut low, mut high, mut sum) = (0, f64::INFINITY, 0.0f64, 0.0);
        for mesh in meshes {
            let count = mesh["vertices"].as_u64().unwrap();
            let attributes = mesh["attributes"].as_array().unwrap();
            let contrast = attributes
                .iter()
                .find(|a| a["name"] == "_CONTRAST")
                .unwrap_or_else(|| panic!("{name}: no _CONTRAST in {mesh}"));
            assert_eq!(contrast["domain"], "POINT", "{name}: {contrast}");
            assert_eq!(contrast["data_type"], "FLOAT", "{name}: {contrast}");
            assert_eq!(
                contrast["length"].as_u64(),
                Some(count),
                "{name}: {contrast}"
            );
            let stats = &contrast["stats"];
            low = low.min(stats["min"].as_f64().unwrap());
            high = high.max(stats["max"].as_f64().unwrap());
            sum += stats["mean"].as_f64().unwrap() * count as f64;
            vertices += count as usize;
            if name.starts_with("box") {
                // The box's colours: renamed under a baked base colour, else kept.
                let colours = if k == gray16 {
                    "Color"
                } else {
                    "_SOURCE_COLOR_0"
                };
                assert!(
                    attributes.iter().any(|a| a["name"] == colours),
                    "{name}: {colours} in {mesh}"
                );
            }
        }
        let names: Vec<&str> = meshes[0]["attributes"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|a| a["name"].as_str())
            .filter(|n| n.starts_with('_'))
            .collect();
        println!(
            "Blender {blender}: {name}: {} mesh objects, {vertices} vertices, custom attributes \
             {names:?}, _CONTRAST in [{low:.4}, {high:.4}]",
            meshes.len()
        );
        assert_eq!(vertices, file.contrast.len(), "{name}: vertices");
        let (file_low, file_high) = file
            .contrast
            .iter()
            .fold((f32::INFINITY, 0.0f32), |(l, h), &c| (l.min(c), h.max(c)));
        let file_mean = file.contrast.iter().map(|&c| c as f64).sum::<f64>() / vertices as f64;
        assert_eq!((low as f32, high as f32), (file_low, file_high), "{name}");
        assert!((sum / vertices as f64 - file_mean).abs() < 1e-6, "{name}");
        let materials = report["materials"].as_array().unwrap();
        assert!(!materials.is_empty(), "{name}");
        for material in materials {
            let image = &material["image"];
            if k == gray16 {
                assert_ne!(image["name"], "gabornorm noise", "{name}: {material}");
                continue;
            }
            assert_eq!(material["from_node"], "TEX_IMAGE", "{name}: {material}");
            assert_eq!(image["name"], "gabornorm noise", "{name}: {material}");
            assert_eq!(image["size"], serde_json::json!([side, side]), "{name}");
        }
        let images = &report["images"];
        let baked = images
            .as_array()
            .unwrap()
            .iter()
            .find(|i| i["name"] == "gabornorm noise")
            .unwrap_or_else(|| panic!("{name}: the baked image is loaded: {images}"));
        assert_eq!(baked["size"], serde_json::json!([side, side]), "{name}");
    }
}

/// The GPU's texture-space rasterization (`GpuRenderer::bake_texels`, through
/// the application's `backend::bake_job`) against the CPU reference, the boot through its atlas, boot
/// LUT. Both shade the same points with the same functions: the differences are WGSL's
/// cos/sin/exp accuracy (about 1e-3 of sigma, 0.05/255 of the LUT coordinate) except where
/// a value sits on the leather LUT's hard step, and texel centres on a shared edge, which
/// the rasterizer's tie rule gives to one triangle and the CPU to the other.
#[test]
fn the_gpu_bakes_the_cpu_texture() {
    let Some(_) = common::gpu() else { return };
    let job = gabornorm_cli::demo::demo_scenes(64, 1).remove(0).job;
    let prepared = prepare(Mesh::load(&root().join("meshes/boot.obj")).unwrap(), &job).unwrap();
    let cpu = bake(&prepared, &job, &settings(Some(1024))).unwrap();
    let gpu = gabornorm_cli::backend::bake_job(
        &prepared,
        &job,
        &settings(Some(1024)),
        gabornorm_cli::backend::Backend::Gpu,
    )
    .unwrap();
    let (a, b) = (cpu.texture.unwrap(), gpu.texture.unwrap());
    let differences: Vec<i32> = a
        .rgb
        .iter()
        .flatten()
        .zip(b.rgb.iter().flatten())
        .map(|(x, y)| (*x as i32 - *y as i32).abs())
        .collect();
    let mean = differences.iter().sum::<i32>() as f64 / differences.len() as f64;
    let over = differences.iter().filter(|&&d| d > 2).count() as f64 / differences.len() as f64;
    println!(
        "GPU vs CPU bake, 1024^2: mean |d| {mean:.3}/255, {:.4} % of the samples over 2/255",
        100.0 * over
    );
    assert!(mean < 0.5 && over < 1e-3, "mean {mean}, over {over}");
}

/// Baking with the footprint filter (`--filter`): a small texture's texels are the surface
/// patches they cover, not point samples of it. The boot (gray LUT) at 256^2, filtered and
/// not, against a 2048^2 unfiltered bake of the same layout averaged over each texel's 8 x 8
/// block (in linear light; 13,805 blocks wholly inside triangles): mean |d| 6.7/255
/// filtered, 12.6/255 unfiltered (limit 0.75x). The GPU's texture-space bake filters as the
/// CPU does (its screen derivatives are the texel's footprint): mean |d| 0.07/255 (limit
/// 0.75/255).
#[test]
fn a_filtered_bake_averages_what_a_texel_covers() {
    use gabornorm::colour::{linear_to_srgb, srgb_to_linear};
    let mut job = gabornorm_cli::demo::demo_scenes(64, 1).remove(0).job;
    let prepared = prepare(Mesh::load(&root().join("meshes/boot.obj")).unwrap(), &job).unwrap();
    job.lut = Lut::gray();
    // One layout for both sizes (an atlas made for 256^2), so that a texel and its block
    // cover the same patch.
    let layout =
        gabornorm::bake::atlas::layout(&prepared.shaded.mesh, 256, Default::default()).unwrap();
    let texture = |size: u32, filter: bool| {
        let look = TexelLook {
            lut: &job.lut,
            tone: &job.tone,
            content: TextureContent::Lut,
            filter,
        };
        bake_over(&prepared.shaded, &layout, size, &look, None).unwrap()
    };
    let fine = texture(2048, false);
    let plain = texture(256, false);
    let filtered = texture(256, true);
    job.render.filter = true;
    let (mut d_plain, mut d_filtered, mut blocks) = (0.0f64, 0.0f64, 0usize);
    for y in 0..256usize {
        for x in 0..256usize {
            let block: Vec<usize> = (0..64)
                .map(|k| (8 * y + k / 8) * 2048 + 8 * x + k % 8)
                .collect();
            if !plain.inside[y * 256 + x] || !block.iter().all(|&i| fine.inside[i]) {
                continue;
            }
            for c in 0..3 {
                let mean = block
                    .iter()
                    .map(|&i| srgb_to_linear(f32::from(fine.rgb[i][c]) / 255.0))
                    .sum::<f32>()
                    / 64.0;
                let target = f64::from(linear_to_srgb(mean)) * 255.0;
                d_plain += (f64::from(plain.rgb[y * 256 + x][c]) - target).abs();
                d_filtered += (f64::from(filtered.rgb[y * 256 + x][c]) - target).abs();
            }
            blocks += 1;
        }
    }
    let (d_plain, d_filtered) = (
        d_plain / (3 * blocks) as f64,
        d_filtered / (3 * blocks) as f64,
    );
    println!(
        "{blocks} texels: mean |d| from the 2048^2 block means: unfiltered {d_plain:.2}/255, \
         filtered {d_filtered:.2}/255"
    );
    assert!(blocks > 5_000, "{blocks}");
    assert!(d_filtered < 0.75 * d_plain, "{d_filtered} vs {d_plain}");

    let Some(_) = common::gpu() else { return };
    let gpu = gabornorm_cli::backend::bake_job(
        &prepared,
        &job,
        &settings(Some(256)),
        gabornorm_cli::backend::Backend::Gpu,
    )
    .unwrap()
    .texture
    .unwrap();
    let cpu = bake(&prepared, &job, &settings(Some(256)))
        .unwrap()
        .texture
        .unwrap();
    let differences: Vec<i32> = cpu
        .rgb
        .iter()
        .flatten()
        .zip(gpu.rgb.iter().flatten())
        .map(|(x, y)| (*x as i32 - *y as i32).abs())
        .collect();
    let mean = differences.iter().sum::<i32>() as f64 / differences.len() as f64;
    let over = differences.iter().filter(|&&d| d > 2).count() as f64 / differences.len() as f64;
    println!(
        "GPU vs CPU filtered bake, 256^2: mean |d| {mean:.3}/255, {:.3} % over 2/255",
        100.0 * over
    );
    assert!(mean < 0.75, "mean {mean}, over {over}");
}

/// Mip level 2 of the boot's atlas texture (4 x 4 texel blocks) over the layout's edges:
/// a block's mean over all 16 texels against its mean over the texels inside triangles
/// only, for the baked texture and for the same texture with its gutters left black (an
/// undilated bake). The gutters hold copies of the nearest surface texels, so they move a
/// block's mean by the noise's own variation within the block (the boot LUT's dark cells
/// are a few texels wide), not towards a background.
#[test]
fn gutters_keep_mip_level_2_on_the_surface() {
    let job = gabornorm_cli::demo::demo_scenes(64, 1).remove(0).job;
    let prepared = prepare(Mesh::load(&root().join("meshes/boot.obj")).unwrap(), &job).unwrap();
    let texture = bake(&prepared, &job, &settings(Some(1024)))
        .unwrap()
        .texture
        .unwrap();
    let n = texture.size as usize;
    let mip_error = |black_gutters: bool| {
        let mut differences = Vec::new();
        for by in (0..n).step_by(4) {
            for bx in (0..n).step_by(4) {
                let (mut all, mut inside, mut count) = (Vec3::ZERO, Vec3::ZERO, 0);
                for y in by..by + 4 {
                    for x in bx..bx + 4 {
                        let i = y * n + x;
                        let c = Vec3::from_array(texture.rgb[i].map(|v| v as f32));
                        if texture.inside[i] {
                            inside += c;
                            count += 1;
                            all += c;
                        } else if !black_gutters {
                            all += c;
                        }
                    }
                }
                if count > 0 && count < 16 {
                    differences.push((all / 16.0 - inside / count as f32).abs().max_element());
                }
            }
        }
        differences.sort_by(f32::total_cmp);
        let mean = differences.iter().sum::<f32>() / differences.len() as f32;
        (
            mean,
            differences[differences.len() * 99 / 100],
            differences.len(),
        )
    };
    let (mean, p99, blocks) = mip_error(false);
    let (black_mean, black_p99, _) = mip_error(true);
    println!(
        "mip level 2, {blocks} blocks on a chart edge, |all - inside| in 1/255: dilated mean \
         {mean:.2} p99 {p99:.2}; black gutters mean {black_mean:.2} p99 {black_p99:.2}"
    );
    assert!(
        mean < 0.2 * black_mean && p99 < 0.5 * black_p99,
        "{mean} {p99} vs {black_mean} {black_p99}"
    );
}

/// Replaces every texture reference's `index` in `value` by what the texture reads: its
/// sampler's JSON and its image's JSON less the MIME type (an image the loader could not
/// read is written as a grey PNG).
fn resolve_textures(value: &mut serde_json::Value, scene: &gabornorm::mesh::scene::SourceScene) {
    let Some(map) = value.as_object_mut() else {
        return;
    };
    for (key, inner) in map.iter_mut() {
        let index = inner.get("index").and_then(serde_json::Value::as_u64);
        match index.filter(|_| key.ends_with("Texture")) {
            Some(index) => {
                let texture = &scene.textures[index as usize];
                let image = texture["source"].as_u64().map(|i| {
                    let mut json = scene.images[i as usize].json.clone();
                    json.remove("mimeType");
                    json
                });
                let sampler = texture["sampler"]
                    .as_u64()
                    .map(|s| scene.samplers[s as usize].clone());
                inner["index"] = serde_json::json!({ "image": image, "sampler": sampler });
            }
            None => resolve_textures(inner, scene),
        }
    }
}

/// A glTF file's structure survives the bake: for a hierarchy with transforms (vertex
/// colours under three ancestors), six meshes of several primitives and materials (Kenney's
/// alien), an instanced mesh (two nodes, one mesh), a skinned mesh (the fox, bind pose) and
/// a textured material (the shoe), the baked file reads back with the same nodes (names,
/// transforms, extras, world matrices), one mesh per instance, the same primitives and
/// materials (all but the base colour), only the images still read, the same triangles in the same order at the same
/// world positions, the same extra attributes and the contrast exactly.
#[test]
fn the_source_hierarchy_materials_and_names_are_kept() {
    let dir = scratch("bake-hierarchy");
    let job = JobSettings {
        stationarity_wavelengths: 1.0,
        ..Default::default()
    };
    for file in [
        "tests/data/gltf/box_vertex_colors.glb",
        "tests/data/gltf/kenney_alien.glb",
        "tests/data/gltf/simple_meshes_embedded.gltf",
        "tests/data/gltf/fox.glb",
        "tests/data/real/shoe_gltf/MaterialsVariantsShoe.gltf",
    ] {
        let name = Path::new(file).file_name().unwrap().to_string_lossy();
        let (mesh, source) =
            Mesh::load_with_scene(&root().join(file), &Default::default()).unwrap();
        let source = source.unwrap();
        let prepared = prepare(mesh, &job).unwrap();
        let mut settings = settings(Some(128));
        settings.source = Some(std::sync::Arc::new(source.clone()));
        let baked = bake(&prepared, &job, &settings).unwrap();
        let path = write(&dir, &format!("{name}.glb"), &baked.glb);
        let (loaded, read) = Mesh::load_with_scene(&path, &Default::default()).unwrap();
        let read = read.unwrap();
        let shaded = &prepared.shaded.mesh;

        // Nodes: the same visits, JSON (names, transforms, extras) and world matrices.
        assert_eq!(read.nodes.len(), source.nodes.len(), "{name}: nodes");
        for (a, b) in read.nodes.iter().zip(&source.nodes) {
            assert_eq!(a.json, b.json, "{name}: node JSON");
            assert_eq!(a.children, b.children, "{name}: children");
            assert!(a.world.abs_diff_eq(b.world, 1e-9), "{name}: world matrix");
        }
        assert_eq!(read.roots, source.roots, "{name}: roots");
        // Parts: the same node and material for each, one mesh per node instance.
        assert_eq!(read.parts.len(), source.parts.len(), "{name}: primitives");
        for (a, b) in read.parts.iter().zip(&source.parts) {
            assert_eq!(a.node, b.node, "{name}: part node");
            // A primitive without a material gets the baked one, after the source's.
            let expected = b.material.unwrap_or(source.materials.len());
            assert_eq!(a.material, Some(expected), "{name}: part material");
            assert_eq!(
                read.meshes[a.mesh].name, source.meshes[b.mesh].name,
                "{name}: mesh name"
            );
            assert_eq!(
                read.meshes[a.mesh].extras.as_ref().unwrap()["gabornorm"]["parameters"],
                gabornorm::bake::document::PARAMETERS_POINTER,
                "{name}: the mesh's extras point to the parameters"
            );
        }
        let instances: std::collections::BTreeSet<_> =
            source.parts.iter().map(|p| p.node).collect();
        assert_eq!(
            read.meshes.len(),
            instances.len(),
            "{name}: one mesh per instance"
        );
        // Materials: all but the base colour as they were; the base colour the baked texture.
        assert_eq!(
            read.materials.len(),
            source.materials.len().max(1),
            "{name}"
        );
        for (m, (a, b)) in read.materials.iter().zip(&source.materials).enumerate() {
            // Textures are compared by what they read (the file renumbers them once the
            // replaced base-colour images are gone).
            let strip = |v: &serde_json::Value, scene: &gabornorm::mesh::scene::SourceScene| {
                let mut v = v.clone();
                resolve_textures(&mut v, scene);
                if let Some(pbr) = v
                    .get_mut("pbrMetallicRoughness")
                    .and_then(|p| p.as_object_mut())
                {
                    pbr.remove("baseColorTexture");
                    pbr.remove("baseColorFactor");
                    if pbr.is_empty() {
                        v.as_object_mut().unwrap().remove("pbrMetallicRoughness");
                    }
                }
                v
            };
            assert_eq!(strip(a, &read), strip(b, &source), "{name}: material {m}");
            if !source.parts.iter().any(|p| p.material == Some(m)) {
                continue; // unused (e.g. the shoe's variants): left as it was
            }
            let base = &a["pbrMetallicRoughness"]["baseColorTexture"]["index"];
            assert_eq!(
                base.as_u64(),
                Some(read.textures.len() as u64 - 1),
                "{name}: material {m} shows the baked texture"
            );
        }
        // Images: the source's that a written texture still reads, and the baked one; a
        // base-colour image the baked texture replaced is not carried along.
        let read_by_textures: std::collections::BTreeSet<u64> = read
            .textures
            .iter()
            .filter_map(|t| t["source"].as_u64())
            .collect();
        assert_eq!(
            read_by_textures.len(),
            read.images.len(),
            "{name}: every image is read"
        );
        assert!(
            read.images.len() <= source.images.len() + 1,
            "{name}: images"
        );
        assert_eq!(
            read.images.last().unwrap().json["name"],
            "gabornorm noise",
            "{name}: the baked image"
        );
        // Geometry: the same triangles in the same order at the same world positions, the
        // extra attributes and the contrast at every corner.
        assert_eq!(loaded.triangles.len(), shaded.triangles.len(), "{name}");
        let file = read_baked(&path).unwrap();
        let contrast = prepared.shaded.vertex_contrast.as_deref().unwrap();
        let layout = baked.layout.as_ref().unwrap();
        let frame = prepared.frame;
        let mut worst = 0.0f64;
        for (t, (read_t, layout_t)) in loaded.triangles.iter().zip(&layout.triangles).enumerate() {
            let corners = |tri: &[u32; 3]| tri.map(|v| v as usize);
            let (mut a, b) = (
                corners(read_t),
                layout_t.map(|v| layout.xref[v as usize] as usize),
            );
            // A mirrored node's triangles are written flipped back; compare as a rotation.
            let world = |i: usize| loaded.origin + loaded.positions[i].as_dvec3();
            if (world(a[0]) - frame.to_world(shaded.positions[b[0]])).length() > 1e-6 * frame.scale
            {
                a.swap(1, 2);
            }
            for k in 0..3 {
                let error = (world(a[k]) - frame.to_world(shaded.positions[b[k]])).length();
                worst = worst.max(error / frame.scale);
                assert_eq!(
                    file.contrast[a[k]], contrast[b[k]],
                    "{name}: triangle {t} contrast"
                );
                for attribute in &shaded.attributes {
                    // Vertex colours would tint the baked base colour: renamed.
                    let written = match attribute.name.starts_with("COLOR_") {
                        true => format!("_SOURCE_{}", attribute.name),
                        false => attribute.name.clone(),
                    };
                    let read = loaded
                        .attributes
                        .iter()
                        .find(|x| x.name == written)
                        .unwrap_or_else(|| panic!("{name}: {} kept as {written}", attribute.name));
                    assert_eq!(
                        read.get(a[k]),
                        attribute.get(b[k]),
                        "{name}: {}",
                        attribute.name
                    );
                }
            }
        }
        println!(
            "{name}: {} nodes, {} primitives in {} meshes, {} triangles, attributes {:?}, \
             largest position error {worst:.1e} of the diagonal",
            read.nodes.len(),
            read.parts.len(),
            read.meshes.len(),
            loaded.triangles.len(),
            loaded
                .attributes
                .iter()
                .map(|a| &a.name)
                .collect::<Vec<_>>()
        );
        assert!(
            worst < 1e-6,
            "{name}: positions off by {worst} of the diagonal"
        );
    }
}

/// The file alone reproduces the shading: `extras.gabornorm.preset` is the look as a
/// preset, and `render BAKED.glb --preset` of it gives the render of the source mesh with
/// that look (the baked mesh is the one shaded: subdivided already, the same bounding box,
/// so the same noise frame). Kenney's alien, through its hierarchy and a hexagonal
/// spectrum, and, with a texture, the hat (an automatic atlas: its UV seams duplicate
/// vertices, and the atlas UVs are not the source's) and the shoe (its own UVs, with
/// seams), all with the default `--tangent uv`: the preset reads the tangent frame the noise
/// used from `_DIRECTION` (before it did, the hat's atlas tangents put it at FLIP 0.0036
/// over the mesh, and 0.0128 on the meshes of issue 21). Gray LUT: a LUT's hard step would
/// turn rounding differences into full steps.
#[test]
fn the_preset_in_the_file_renders_the_same_image() {
    let dir = scratch("bake-preset");
    for (mesh, extra, limit) in [
        // The limit of renders that differ by f32 rounding only (GPU vs CPU): positions
        // and normals pass through the node's inverse transform and back (3e-8 of the
        // diagonal), which moves a ray's hit and the tangent frame by as much.
        ("tests/data/gltf/kenney_alien.glb", vec![], 0.005),
        // One node of the local frame: the same image (0.0000 measured; 0.0036 from the
        // atlas's tangents before _DIRECTION).
        ("meshes/hat.obj", vec!["--texture", "256"], 0.001),
        // Coincident inner and outer layers make its hits sensitive to rounding (its GPU
        // render is 0.028 from the CPU's over the mesh): 0.0114 measured, 0.0064 with plain
        // contrast passes and 0.0107 before `_DIRECTION`. The Chebyshev schedule weighs the
        // contrast's small-scale modes more, so the surface windows of the file (its seams
        // split vertices) and of the source differ a little more, spread over the whole shoe
        // (no spot stands out in the FLIP map).
        (
            "tests/data/real/shoes01.obj",
            vec!["--texture", "256"],
            0.015,
        ),
    ] {
        let stem = Path::new(mesh)
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let source = root().join(mesh);
        let baked = dir.join(format!("{stem}.glb"));
        let look = ["--psd", "hexa", "--seed", "11", "--orientation", "20"];
        let mut args = vec![
            "bake",
            source.to_str().unwrap(),
            "-o",
            baked.to_str().unwrap(),
        ];
        args.extend(look);
        args.extend(extra);
        let (status, out, err) = gabornorm(&args);
        assert!(status.success(), "{out}{err}");
        let bytes = std::fs::read(&baked).unwrap();
        let parameters = common::glb_json(&bytes)
            .pointer(gabornorm::bake::document::PARAMETERS_POINTER)
            .cloned()
            .unwrap();
        assert_eq!(
            parameters["preset"]["orientation-map"], "direction:_DIRECTION",
            "{stem}: the preset reads the baked tangent frame"
        );
        let preset = dir.join(format!("{stem}.json"));
        std::fs::write(&preset, parameters["preset"].to_string()).unwrap();
        let render = |input: &Path, look: &[&str], out: &str| {
            let out = dir.join(out);
            let mut args = vec!["render", input.to_str().unwrap()];
            args.extend(look);
            args.extend([
                "--size",
                "160",
                "--backend",
                "cpu",
                "-o",
                out.to_str().unwrap(),
            ]);
            let (status, stdout, stderr) = gabornorm(&args);
            assert!(status.success(), "{stdout}{stderr}");
            image::open(out).unwrap().to_rgb8()
        };
        let from_file = render(
            &baked,
            &["--preset", preset.to_str().unwrap()],
            &format!("{stem}_from_file.png"),
        );
        let from_source = render(&source, &look, &format!("{stem}_from_source.png"));
        let (report, _) = gabornorm::diff::diff_images(&from_source, &from_file).unwrap();
        let fg = report.foreground.map_or(report.flip_mean, |f| f.flip_mean);
        println!("{stem}: render of the baked file vs of the source: {report}");
        assert!(fg < limit, "{stem}: FLIP {fg} over the mesh");
    }
}

/// Inputs with parts that are not valid glTF (issue 24): images whose bytes are not what
/// their mimeType says or not an image at all, a JPEG signature before garbage, a material
/// naming a texture that does not exist, a texture naming an image that does not, a node
/// with the zero quaternion and one of half length. Bake repairs or drops each with a
/// warning on stderr, exits 0, and every file it writes, with and without a baked texture,
/// passes the Khronos validator with no error and no warning.
#[test]
fn invalid_parts_of_an_input_are_repaired_or_dropped() {
    let Some(validator) = validator() else { return };
    let dir = scratch("bake-invalid-parts");
    let mut png = Vec::new();
    image::RgbImage::from_pixel(2, 2, image::Rgb([200, 10, 10]))
        .write_with_encoder(image::codecs::png::PngEncoder::new(&mut png))
        .unwrap();
    let no_edit = |_: &mut serde_json::Value| {};
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "png_called_gif",
            common::textured_quad(&png, "image/gif", no_edit),
            "not the \"image/gif\"",
        ),
        (
            "gif",
            common::textured_quad(b"GIF89a\x01\0\x01\0\0\0\0;", "image/gif", no_edit),
            "grey texel",
        ),
        (
            "html",
            common::textured_quad(b"<html><body>hi</body></html>", "text/html", no_edit),
            "grey texel",
        ),
        (
            "jpeg_garbage",
            common::textured_quad(
                b"\xFF\xD8\xFF\xE0garbage, not a JPEG",
                "image/jpeg",
                no_edit,
            ),
            "grey texel",
        ),
        (
            "missing_texture",
            common::textured_quad(&png, "image/png", |j| {
                j["materials"][0]["occlusionTexture"] = serde_json::json!({ "index": 5 });
            }),
            "reference(s) to a missing texture dropped",
        ),
        (
            "missing_image",
            common::textured_quad(&png, "image/png", |j| {
                j["textures"] = serde_json::json!([{ "source": 0 }, { "source": 3 }]);
                j["materials"][0]["occlusionTexture"] = serde_json::json!({ "index": 1 });
            }),
            "names no image that exists",
        ),
        (
            "zero_quaternion",
            common::textured_quad(&png, "image/png", |j| {
                j["nodes"][0]["rotation"] = serde_json::json!([0.0, 0.0, 0.0, 0.0]);
            }),
            "has no direction",
        ),
        (
            "half_quaternion",
            common::textured_quad(&png, "image/png", |j| {
                j["nodes"][0]["rotation"] = serde_json::json!([0.0, 0.0, 0.0, 0.5]);
            }),
            "not a unit quaternion",
        ),
    ];
    let mut arguments = Vec::new();
    for (name, bytes, warning) in &cases {
        let input = write(&dir, &format!("{name}.glb"), bytes);
        for texture in [None, Some("64")] {
            let out = dir.join(format!("{name}_{}.glb", texture.unwrap_or("none")));
            let mut args = vec!["bake", input.to_str().unwrap(), "-o", out.to_str().unwrap()];
            args.extend(texture.map(|t| ["--texture", t]).into_iter().flatten());
            let (status, stdout, stderr) = gabornorm(&args);
            assert!(status.success(), "{name}: {stdout}{stderr}");
            assert!(
                stderr.contains(warning),
                "{name}: no '{warning}' in:\n{stderr}"
            );
            arguments.push(out.display().to_string());
        }
    }
    let report = validate(&validator, &arguments);
    assert_eq!(report.lines().count(), 2 * cases.len());
}

/// A scene of many instances of one quad (issue 24): the look's parameters are written once
/// (`asset.extras.gabornorm`, every mesh pointing to them) and the vertex attributes share
/// their buffer views, so the file grows by about 1.1 KB per instance (the quad's 168 bytes of
/// data, five accessors, its mesh and node; 2.8 KB before, most of it the parameters); it
/// passes the validator. An atlas too small for its pieces is refused at once with the side that fits.
#[test]
fn instanced_scenes_write_the_look_once() {
    let dir = scratch("bake-instanced");
    let instances = 2000;
    let (json, bin) = common::instanced_quads(instances);
    let input = write(&dir, "quads.glb", &common::glb(&json, &bin));
    let out = dir.join("baked.glb");
    let (status, stdout, stderr) =
        gabornorm(&["bake", input.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert!(status.success(), "{stdout}{stderr}");
    let bytes = std::fs::read(&out).unwrap();
    let text = String::from_utf8_lossy(&bytes);
    assert_eq!(
        text.matches("\"noise_centre\":").count(),
        1,
        "the parameters once"
    );
    let json = common::glb_json(&bytes);
    assert_eq!(json["meshes"].as_array().unwrap().len(), instances);
    assert_eq!(
        json["asset"]["copyright"], "CC0, test data",
        "the licence is kept"
    );
    assert!(
        json["bufferViews"].as_array().unwrap().len() <= 8,
        "shared views: {}",
        json["bufferViews"]
    );
    let per_instance = bytes.len() as f64 / instances as f64;
    println!("{} bytes, {per_instance:.0} per instance", bytes.len());
    assert!(per_instance < 1200.0, "{per_instance} bytes per instance");
    if let Some(validator) = validator() {
        validate(&validator, &[out.display().to_string()]);
    }
    let (status, _, stderr) = gabornorm(&[
        "bake",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--texture",
        "256",
    ]);
    assert!(!status.success());
    assert!(
        stderr.contains("2000 unconnected pieces") && stderr.contains("--texture 512"),
        "{stderr}"
    );
}

/// Baking a baked file replaces its texture (issue 24): the file does not grow over
/// re-bakes, and the fox's original base-colour image, which the baked texture replaces,
/// is not carried along unused.
#[test]
fn a_rebake_replaces_and_does_not_accumulate() {
    let dir = scratch("bake-rebake");
    let mut input = root().join("tests/data/gltf/fox.glb");
    let mut sizes = Vec::new();
    for k in 0..4 {
        let out = dir.join(format!("fox{k}.glb"));
        let (status, stdout, stderr) = gabornorm(&[
            "bake",
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--texture",
            "128",
        ]);
        assert!(status.success(), "{stdout}{stderr}");
        let bytes = std::fs::read(&out).unwrap();
        let json = common::glb_json(&bytes);
        let images = json["images"].as_array().unwrap();
        assert_eq!(images.len(), 1, "bake {k}: {images:?}");
        assert_eq!(images[0]["name"], "gabornorm noise");
        assert_eq!(json["textures"].as_array().unwrap().len(), 1);
        sizes.push(bytes.len());
        input = out;
    }
    assert!(
        sizes
            .iter()
            .all(|&s| s.abs_diff(sizes[0]) * 100 <= sizes[0]),
        "sizes over re-bakes: {sizes:?}"
    );
}

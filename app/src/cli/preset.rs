//! Preset files: the look of a render (`LookArgs`: spectrum, noise, contrast, tone, LUT,
//! camera, size) as a JSON object of `render` option names and values, e.g.
//! `{"psd": "hexa", "stationarity": 4, "lut": "boot", "unlit": true}`. The viewer saves
//! them; `render --preset` and `view --preset` read them, and the options typed on the
//! command line win over the preset's. One source of truth: a preset is parsed by the same
//! clap definitions as the command line, so it is validated the same way and every option
//! of the look can be preset.

use std::ffi::OsString;
use std::path::Path;

use clap::{CommandFactory, Parser};
use gabornorm::mesh::ExternalFiles;
use gabornorm::{Error, Result};

use super::render::LookArgs;
use crate::stdout::escape_controls;

/// Largest preset file read (a preset is a few hundred bytes).
const MAX_PRESET_BYTES: u64 = 64 * 1024;

/// A JSON object's entries in file order; a key given twice is an error.
struct Entries(Vec<(String, serde_json::Value)>);

impl<'de> serde::Deserialize<'de> for Entries {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = Entries;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a JSON object of option names and values")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> std::result::Result<Entries, A::Error> {
                let mut entries: Vec<(String, serde_json::Value)> = Vec::new();
                while let Some((key, value)) = map.next_entry::<String, serde_json::Value>()? {
                    if entries.iter().any(|(k, _)| *k == key) {
                        return Err(serde::de::Error::custom(format!(
                            "the option '{}' is given twice",
                            escape_controls(&key)
                        )));
                    }
                    entries.push((key, value));
                }
                Ok(Entries(entries))
            }
        }
        d.deserialize_map(Visit)
    }
}

/// The look's options alone, for parsing a preset.
#[derive(Parser, Debug)]
#[command(no_binary_name = true)]
struct PresetOptions {
    #[command(flatten)]
    look: LookArgs,
}

fn preset_error(path: &Path, reason: impl Into<String>) -> Error {
    Error::Preset {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// The option names a preset may hold (the long names of `LookArgs`).
pub fn option_names() -> Vec<String> {
    PresetOptions::command()
        .get_arguments()
        .filter_map(|a| a.get_long().map(str::to_string))
        .filter(|name| name != "help")
        .collect()
}

/// Whether an option's value names a file.
type NamesAFile = fn(&str) -> bool;

/// The options whose value may name a file, and whether a value of theirs does (the rest
/// are built-in names or `attribute:`/`direction:` references).
const FILE_OPTIONS: [(&str, NamesAFile); 6] = [
    ("psd", |v| {
        !gabornorm::pipeline::SpectrumChoice::NAMES.contains(&v) && v != "blue"
    }),
    ("lut", |v| {
        let name = v.trim().to_ascii_lowercase();
        !gabornorm::lut::Lut::names().contains(&name.as_str()) && name != "grey"
    }),
    ("contrast-map", names_a_file_as_a_map),
    ("orientation-map", names_a_file_as_a_map),
    ("frequency-map", names_a_file_as_a_map),
    ("dominance-map", names_a_file_as_a_map),
];

fn names_a_file_as_a_map(value: &str) -> bool {
    !value.starts_with("attribute:") && !value.starts_with("direction:")
}

/// The preset at `path` as command-line options (`--name=value`, `--flag`), checked: the
/// file is a JSON object whose keys are options of the look and whose values are strings,
/// numbers or booleans that the options accept. A preset is a shared file, so the files it
/// names (PSD image, LUT strip, maps) resolve in its own folder under `policy`, as a glTF
/// file's URIs do: by default relative paths inside that folder, no `..`, no absolute
/// paths, no links out.
pub fn options(path: &Path, policy: ExternalFiles) -> Result<Vec<OsString>> {
    let bytes = gabornorm::budget::read_bounded(path, MAX_PRESET_BYTES, "64 KiB", preset_error)?;
    // In file order, refusing a key given twice (a map would keep the last one silently).
    let Entries(map) = serde_json::from_slice(&bytes).map_err(|e| {
        let reason = match e.classify() {
            serde_json::error::Category::Data => {
                let message = e.to_string();
                match message.split(" at line").next() {
                    Some(m) if m.starts_with("invalid type") => {
                        "a preset is a JSON object of option names and values".to_string()
                    }
                    Some(m) => m.to_string(),
                    None => message,
                }
            }
            _ => format!("not valid JSON: {e}"),
        };
        preset_error(path, reason)
    })?;
    let names = option_names();
    let mut out = Vec::with_capacity(map.len());
    for (key, value) in &map {
        if !names.contains(key) {
            return Err(preset_error(
                path,
                // Escaped here, not only when printed: the message stays one line (a key
                // may hold a newline).
                format!(
                    "unknown option '{}' (a preset holds: {})",
                    escape_controls(key),
                    names.join(", ")
                ),
            ));
        }
        let text = match value {
            serde_json::Value::Bool(true) => {
                out.push(format!("--{key}").into());
                continue;
            }
            serde_json::Value::Bool(false) | serde_json::Value::Null => continue,
            serde_json::Value::String(s) => {
                match FILE_OPTIONS.iter().find(|(k, _)| *k == key.as_str()) {
                    Some((_, names_a_file)) if names_a_file(s) => {
                        let folder = gabornorm::mesh::asset_folder(path).unwrap_or(Path::new("."));
                        let file = policy.resolve(folder, Path::new(s)).map_err(|why| {
                            preset_error(
                                path,
                                format!(
                                    "'{key}': the file {s:?} is refused: {why} (a preset's files \
                                 resolve in its folder; --external-files sets the policy)"
                                ),
                            )
                        })?;
                        file.to_string_lossy().into_owned()
                    }
                    _ => s.clone(),
                }
            }
            serde_json::Value::Number(n) => n.to_string(),
            _ => {
                return Err(preset_error(
                    path,
                    format!("'{key}' must be a string, a number or a boolean"),
                ));
            }
        };
        out.push(format!("--{key}={text}").into());
    }
    // Parsed alone first, so that a bad value is reported against the preset.
    PresetOptions::try_parse_from(&out).map_err(|e| {
        let message = e.to_string();
        let first = message.lines().next().unwrap_or("").trim();
        preset_error(path, first.trim_start_matches("error: ").to_string())
    })?;
    Ok(out)
}

/// The look a preset file describes (defaults for what it leaves out).
// The viewer loads and saves presets; `render` and `bake` only read their options.
#[cfg_attr(not(feature = "viewer"), allow(dead_code))]
pub fn read(path: &Path, policy: ExternalFiles) -> Result<LookArgs> {
    let options = options(path, policy)?;
    PresetOptions::try_parse_from(&options)
        .map(|p| p.look)
        .map_err(|e| preset_error(path, e.to_string()))
}

/// `look` as a preset (pretty JSON, every option of the look, numbers in their shortest
/// form).
// The viewer loads and saves presets; `render` and `bake` only read their options.
#[cfg_attr(not(feature = "viewer"), allow(dead_code))]
pub fn to_json(look: &LookArgs) -> String {
    serde_json::to_string_pretty(&to_value(look)).unwrap_or_default() + "\n"
}

/// `look` as a preset object: every option of the look, numbers in their shortest form
/// (what `bake` writes into the file's `extras`, and [`to_json`] prints).
pub fn to_value(look: &LookArgs) -> serde_json::Value {
    let mut value = serde_json::to_value(look).unwrap_or_default();
    if let serde_json::Value::Object(map) = &mut value {
        for v in map.values_mut() {
            // f32 fields widen to f64 with their binary tails (0.15 -> 0.15000000596...):
            // written as the shortest decimal that reads back to the same f32.
            if let Some(f) = v.as_f64().filter(|_| v.is_f64())
                && let Some(short) =
                    serde_json::Number::from_f64((f as f32).to_string().parse().unwrap_or(f))
            {
                *v = serde_json::Value::Number(short);
            }
        }
    }
    value
}

/// Writes `look` as a preset at `path` (atomically: a temporary file renamed into place).
// The viewer loads and saves presets; `render` and `bake` only read their options.
#[cfg_attr(not(feature = "viewer"), allow(dead_code))]
pub fn write(path: &Path, look: &LookArgs) -> Result<()> {
    gabornorm::image_io::write_atomically(path, to_json(look).as_bytes())
}

/// The preset options of a parsed command line inserted right after its subcommand, so that
/// the options typed after them win (the subcommands that take presets let a later option
/// override an earlier one).
pub fn merge(
    argv: &[OsString],
    subcommand: &str,
    preset: &Path,
    policy: ExternalFiles,
) -> Result<Vec<OsString>> {
    let options = options(preset, policy)?;
    let at = argv
        .iter()
        .position(|a| a == subcommand)
        .map_or(argv.len(), |i| i + 1);
    Ok(argv[..at]
        .iter()
        .cloned()
        .chain(options)
        .chain(argv[at..].iter().cloned())
        .collect())
}

/// Serializes a value through its `Display` (sizes as `512x256`).
pub fn as_text<S: serde::Serializer, T: std::fmt::Display>(
    value: &T,
    serializer: S,
) -> std::result::Result<S::Ok, S::Error> {
    serializer.collect_str(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("gabornorm-preset-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path
    }

    fn default_look() -> LookArgs {
        PresetOptions::try_parse_from(Vec::<OsString>::new())
            .unwrap()
            .look
    }

    /// Every option of the look survives a save and a load, so a look found in the viewer
    /// renders offline with the same settings.
    #[test]
    fn presets_round_trip_every_option_of_the_look() {
        let mut look = default_look();
        look.psd = "hexa".into();
        look.lut = "boot".into();
        look.size = super::super::Size {
            width: 300,
            height: 200,
        };
        look.yaw = -12.5;
        look.unlit = true;
        look.normalize = super::super::render::NormalizeArg::None;
        look.noise.frequency = Some(37.25);
        look.noise.stationarity = 6.0;
        look.noise.min_contrast = 0.15;
        look.noise.poisson = true;
        look.noise.seed = 99;
        look.noise.iterations = 3;
        look.noise.contrast_map = Some("attribute:COLOR_0".into());
        look.noise.orientation_map = Some("direction:_FLOW".into());
        look.noise.frequency_map = Some("attribute:_SCALE".into());
        look.noise.frequency_range = "0.25:4".into();
        look.filter = true;
        look.noise.layers = "octaves:3:2:0.6".into();
        look.noise.dominance_map = Some("attribute:_DOM".into());
        let json = to_json(&look);
        assert!(
            json.contains("\"orientation-map\": \"direction:_FLOW\""),
            "{json}"
        );
        assert!(json.contains("\"min-contrast\": 0.15"), "{json}");
        let path = scratch("all.json", &json);
        assert_eq!(read(&path, ExternalFiles::default()).unwrap(), look);
        // Every key written is an option a preset may hold.
        let value: serde_json::Value = serde_json::from_str(&json).unwrap();
        let names = option_names();
        for key in value.as_object().unwrap().keys() {
            assert!(names.contains(key), "{key} is not an option");
        }
        assert_eq!(
            read(
                &scratch("default.json", &to_json(&default_look())),
                ExternalFiles::default()
            )
            .unwrap(),
            default_look()
        );
    }

    #[test]
    fn bad_presets_are_refused_naming_the_file_and_the_option() {
        for (text, expected) in [
            (
                "{\"psd\": \"hexa\", \"colour\": 3}",
                "unknown option 'colour'",
            ),
            ("{\"stationarity\": -1}", "'-1'"),
            ("{\"yaw\": [1, 2]}", "'yaw' must be"),
            ("[1]", "JSON object"),
            (
                "{\"seed\": 1, \"psd\": \"hexa\", \"seed\": 2}",
                "'seed' is given twice",
            ),
            ("{\"psd\": ", "not valid JSON"),
            ("", "not valid JSON"),
        ] {
            let path = scratch("bad.json", text);
            let message = options(&path, ExternalFiles::default())
                .unwrap_err()
                .to_string();
            assert!(
                message.starts_with(&path.display().to_string()),
                "{message}"
            );
            assert!(message.contains(expected), "{text}: {message}");
            assert_eq!(message.lines().count(), 1, "{message}");
        }
    }

    #[test]
    fn command_line_options_win_over_the_preset() {
        let path = scratch(
            "win.json",
            "{\"psd\": \"ring\", \"seed\": 5, \"unlit\": true}",
        );
        let argv: Vec<OsString> = [
            "gabornorm",
            "-v",
            "render",
            "m.obj",
            "-o",
            "x.png",
            "--seed",
            "7",
        ]
        .iter()
        .map(OsString::from)
        .collect();
        let merged = merge(&argv, "render", &path, ExternalFiles::default()).unwrap();
        let cli = super::super::Cli::try_parse_from(&merged).unwrap();
        let super::super::Command::Render(args) = cli.command else {
            panic!("not a render")
        };
        assert_eq!(args.look.psd, "ring");
        assert!(args.look.unlit);
        assert_eq!(args.look.noise.seed, 7);
    }
}

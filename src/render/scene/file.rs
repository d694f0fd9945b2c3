//! The scene file: TOML, read with serde into these sections. Every key is checked (an
//! unknown key is an error, as in pbrt), and every error names the file, line and column.
//! The format is documented in docs/SCENES.md.

use std::collections::BTreeMap;
use std::ops::Range;

use serde::Deserialize;
use toml::Spanned;

use super::error::SceneError;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    #[serde(default)]
    pub render: RenderSection,
    pub camera: Spanned<CameraSection>,
    #[serde(default)]
    pub vpl: VplSection,
    #[serde(default)]
    pub lightcuts: LightcutsSection,
    /// `[photon]`: absent means the defaults ([`PhotonSection::default`]).
    #[serde(default)]
    pub photon: Option<Spanned<PhotonSection>>,
    #[serde(default)]
    pub materials: BTreeMap<String, Spanned<MaterialSection>>,
    #[serde(default, rename = "shape")]
    pub shapes: Vec<Spanned<ShapeSection>>,
    #[serde(default, rename = "light")]
    pub lights: Vec<Spanned<LightSection>>,
}

/// Deserializes each section from a table only. Serde's derive also reads a struct from an
/// array, field by field in order, so `--set photon=[1]` set `photon.photons` and
/// `camera = [1, 2, 3, 4]` said "expected 6 elements"; with `remote = "Self"` the derived code
/// is this impl's inner step, reached only through a map.
macro_rules! tables_only {
    ($($section:ident),*) => {$(
        impl<'de> Deserialize<'de> for $section {
            fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
                struct Table;
                impl<'de> serde::de::Visitor<'de> for Table {
                    type Value = $section;
                    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                        f.write_str("a table (`[section]` or `{ key = value }`), not an array")
                    }
                    fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<$section, A::Error> {
                        $section::deserialize(serde::de::value::MapAccessDeserializer::new(map))
                    }
                }
                deserializer.deserialize_map(Table)
            }
        }
    )*};
}

tables_only!(RenderSection, CameraSection, VplSection, LightcutsSection, PhotonSection, MaterialSection, Rotation, ShapeSection, LightSection);

#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "lowercase")]
pub enum IntegratorKind {
    /// Unbiased path tracing with next-event estimation and MIS.
    Path,
    /// Every gather point against every virtual point light.
    Brute,
    /// Lightcuts over the VPLs, with bounds from s2 or hand-written ones.
    Lightcuts,
    /// Multidimensional lightcuts over all of a pixel's eye rays (s3 bounds).
    Mdlc,
    /// Photon mapping (global and caustic maps, final gathering; progressive over passes).
    Photon,
}

impl IntegratorKind {
    pub fn name(self) -> &'static str {
        match self {
            IntegratorKind::Path => "path",
            IntegratorKind::Brute => "brute",
            IntegratorKind::Lightcuts => "lightcuts",
            IntegratorKind::Mdlc => "mdlc",
            IntegratorKind::Photon => "photon",
        }
    }

    pub fn parse(s: &str) -> Option<IntegratorKind> {
        match s {
            "path" => Some(IntegratorKind::Path),
            "brute" => Some(IntegratorKind::Brute),
            "lightcuts" => Some(IntegratorKind::Lightcuts),
            "mdlc" => Some(IntegratorKind::Mdlc),
            "photon" => Some(IntegratorKind::Photon),
            _ => None,
        }
    }
}

/// `render.bsdf_sampling`: how the path tracer samples the BSDF side of a vertex.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "lowercase")]
pub enum BsdfSampling {
    /// Cosine-weighted about the shading normal.
    Cosine,
    /// From the importance function built from the shader's s2 bound at the vertex.
    Bounds,
}

impl BsdfSampling {
    pub fn name(self) -> &'static str {
        match self {
            BsdfSampling::Cosine => "cosine",
            BsdfSampling::Bounds => "bounds",
        }
    }

    pub fn parse(s: &str) -> Option<BsdfSampling> {
        match s {
            "cosine" => Some(BsdfSampling::Cosine),
            "bounds" => Some(BsdfSampling::Bounds),
            _ => None,
        }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields, default)]
pub struct RenderSection {
    pub width: u32,
    pub height: u32,
    /// Eye rays per pixel (box filter over the pixel square).
    pub spp: u32,
    #[serde(deserialize_with = "seed")]
    pub seed: u64,
    pub integrator: IntegratorKind,
    /// Whether light bounces more than once (global illumination); off = direct light only.
    pub indirect: bool,
    /// Longest path (path tracer) or light path (indirect VPLs), in bounces.
    pub max_depth: u32,
    /// Pixel filter: only `box` (radius 0.5 pixel) for now.
    pub filter: FilterKind,
    /// The path tracer's BSDF-side sampling.
    pub bsdf_sampling: BsdfSampling,
    /// Importance functions built once per bin of view angles and shared by every point of a
    /// material whose shader allows it (`render::importance::table`: the photon mapper, and
    /// the path tracer's bounds sampling); false: one build per point (or pixel).
    pub view_tables: bool,
}

impl Default for RenderSection {
    fn default() -> Self {
        RenderSection { width: 256, height: 256, spp: 1, seed: 0, integrator: IntegratorKind::Path, indirect: false, max_depth: 16, filter: FilterKind::Box, bsdf_sampling: BsdfSampling::Cosine, view_tables: true }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct CameraSection {
    pub position: [f32; 3],
    pub look_at: [f32; 3],
    #[serde(default = "default_up")]
    pub up: [f32; 3],
    /// Full field of view in degrees, on the smaller image axis.
    pub fov: f32,
    #[serde(default)]
    pub aperture: f32,
    pub focus_distance: Option<f32>,
}

fn default_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}

#[derive(Clone, Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields, default)]
pub struct VplSection {
    /// VPLs sampled on the area lights (and directional VPLs for sun and environment).
    pub direct: u32,
    /// Light paths traced for indirect VPLs (only when `render.indirect`).
    pub indirect: u32,
    /// Distances below `min_distance * scene diagonal` count as that distance (the clamp).
    pub min_distance: f32,
}

impl Default for VplSection {
    fn default() -> Self {
        VplSection { direct: 5000, indirect: 50000, min_distance: 0.025 }
    }
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum BoundsKind {
    Interval,
    Analytic,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields, default)]
pub struct LightcutsSection {
    /// Relative error threshold per cluster (of the total estimate).
    pub error: f32,
    pub max_cut: u32,
    pub bounds: BoundsKind,
    /// The spread rule's budget: a cut also refines until the sum over its clusters of
    /// bound^2 / 4 (a bound on the variance of its sum over the representatives' draw) is
    /// within `spread * (error * total)^2` (4: a standard deviation of at most twice the
    /// threshold); 0, the default, turns it off.
    pub spread: f32,
    /// Where the light representatives are drawn: once for the frame in the tree, or per
    /// cut (per eye ray for lightcuts, per pixel for mdlc).
    pub representatives: Representatives,
    /// What mdlc's shader bound over a gather cluster reads: `hulls` of the values that do
    /// not depend on the light direction, exact at the cluster's points (`lift::cluster`),
    /// or `boxes`, s3 over the boxes of the points' inputs.
    pub gather_bounds: GatherBounds,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GatherBounds {
    Hulls,
    Boxes,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Representatives {
    Frame,
    Pixel,
}

impl Default for LightcutsSection {
    fn default() -> Self {
        LightcutsSection { error: 0.02, max_cut: 1000, bounds: BoundsKind::Interval, spread: 8.0, representatives: Representatives::Pixel, gather_bounds: GatherBounds::Hulls }
    }
}

/// `[photon]`: the photon integrator's settings (checked by the scene loader).
#[derive(Clone, Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields, default)]
pub struct PhotonSection {
    /// Photons shot for the global map (per pass).
    pub photons: u32,
    /// Photons shot for the caustic map (per pass), used only when a material is sharp; 0
    /// turns the caustic map off.
    pub caustic_photons: u32,
    /// Photons per radiance estimate (k nearest); in progressive mode, for the first radius.
    pub k: u32,
    /// Final-gather rays per pixel, spread over its eye rays (single pass only).
    pub gather_rays: u32,
    /// K: greedy refinements of the importance function at each scattering event.
    pub refinements: u32,
    /// 1: photon mapping with final gathering; more: progressive (SPPM) passes.
    pub passes: u32,
    /// How photons and gather rays leave a non-sharp material.
    pub sampling: PhotonSampling,
}

impl Default for PhotonSection {
    fn default() -> Self {
        PhotonSection { photons: 200_000, caustic_photons: 200_000, k: 64, gather_rays: 64, refinements: 16, passes: 1, sampling: PhotonSampling::Auto }
    }
}

/// `photon.sampling`: which non-sharp materials photons and gather rays leave by their
/// importance function.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum PhotonSampling {
    /// Those where the importance function removes enough variance to pay (the path
    /// tracer's probe); the others (diffuse ones) by cosine sampling, with no s2 call.
    #[default]
    Auto,
    /// Every material, by its importance function.
    Bounds,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct MaterialSection {
    pub shader: String,
    #[serde(default)]
    pub params: BTreeMap<String, Spanned<toml::Value>>,
    #[serde(default)]
    pub two_sided: bool,
    /// The hand-written bound model for `lightcuts --bounds analytic`: diffuse, phong, ward.
    pub analytic: Option<String>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum Scale {
    Uniform(f32),
    Axes([f32; 3]),
}

#[derive(Clone, Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct Rotation {
    pub axis: [f32; 3],
    /// Degrees, counter-clockwise looking down the axis (right-handed).
    pub angle: f32,
}

/// Declares a kind read from a string: each known name a variant, any other name kept as
/// `Unknown` so that the loader reports it in its own words at the section's place (serde's
/// "unknown variant" would point at the value and list the names differently).
macro_rules! kind_enum {
    ($(#[$meta:meta])* $name:ident { $($(#[$vmeta:meta])* $variant:ident = $text:literal,)* }) => {
        $(#[$meta])*
        #[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
        #[serde(from = "String")]
        pub enum $name {
            $($(#[$vmeta])* $variant,)*
            /// A name that is none of the above (an error when the scene is built).
            Unknown(String),
        }

        impl From<String> for $name {
            fn from(s: String) -> $name {
                match s.as_str() {
                    $($text => $name::$variant,)*
                    _ => $name::Unknown(s),
                }
            }
        }

        impl $name {
            /// The name as written in a scene file.
            pub fn name(&self) -> &str {
                match self {
                    $($name::$variant => $text,)*
                    $name::Unknown(s) => s,
                }
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}

kind_enum! {
    /// `render.filter`.
    FilterKind {
        /// The pixel square (radius 0.5 pixel).
        Box = "box",
    }
}

kind_enum! {
    /// A `[[shape]]`'s `type`.
    ShapeKind {
        /// A Wavefront OBJ mesh (`file`).
        Obj = "obj",
        /// Four `corners`.
        Quad = "quad",
        /// The square [-1,1]^2 in the xy plane, placed by a transform.
        Rectangle = "rectangle",
        /// The cube [-1,1]^3, placed by a transform.
        Box = "box",
        Sphere = "sphere",
        /// Strands grown on an OBJ mesh.
        Fur = "fur",
        /// A closed mesh made from `object`, `detail` and `seed` (geometry::generated).
        Generated = "generated",
    }
}

kind_enum! {
    /// A `[[light]]`'s `type` (area lights are shapes with `emission`).
    LightKind {
        Point = "point",
        Sun = "sun",
        Environment = "environment",
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct ShapeSection {
    /// `obj`, `quad`, `rectangle`, `box`, `sphere`, `fur` or `generated`.
    #[serde(rename = "type")]
    pub kind: ShapeKind,
    pub name: Option<String>,
    pub material: Option<String>,
    pub emission: Option<[f32; 3]>,
    /// obj: the mesh file.
    pub file: Option<String>,
    /// quad: four corners, counter-clockwise around the front normal.
    pub corners: Option<[[f32; 3]; 4]>,
    /// sphere.
    pub center: Option<[f32; 3]>,
    pub radius: Option<f32>,
    pub translate: Option<[f32; 3]>,
    pub rotate: Option<Rotation>,
    pub scale: Option<Scale>,
    pub matrix: Option<[[f32; 4]; 4]>,
    /// fur: strands grown on the OBJ `file` (after its transform), their length, ribbon
    /// width, segments per strand and droop (fraction of the length the tip bends down).
    pub strands: Option<u32>,
    pub length: Option<f32>,
    pub width: Option<f32>,
    pub segments: Option<u32>,
    pub droop: Option<f32>,
    /// generated: the kind of object (`sphere`, `blob`, `vase`, `torus`), its grid's rows
    /// and the seed of its random shape.
    pub object: Option<String>,
    pub detail: Option<u32>,
    #[serde(default, deserialize_with = "optional_seed")]
    pub seed: Option<u64>,
}

/// The largest integer a scene holds: TOML's integers are 64-bit signed.
const MAX_INTEGER: u64 = i64::MAX as u64;

/// A seed, at most 2^63-1. A larger one read from the file alone, but any `--set` rewrites
/// the scene through TOML values, which hold no such integer ("u64 value was too large"), and
/// `--set render.seed=18446744073709551615` was read as a string ("invalid type: string").
fn seed<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<u64, D::Error> {
    let v = u64::deserialize(deserializer)?;
    if v > MAX_INTEGER {
        return Err(serde::de::Error::custom(too_large(&v.to_string())));
    }
    Ok(v)
}

fn optional_seed<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<Option<u64>, D::Error> {
    seed(deserializer).map(Some)
}

fn too_large(integer: &str) -> String {
    format!("{integer} is above 2^63-1 = {MAX_INTEGER}, the largest integer a scene file holds")
}

#[derive(Clone, Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct LightSection {
    /// `point`, `sun` or `environment`.
    #[serde(rename = "type")]
    pub kind: LightKind,
    /// point
    pub position: Option<[f32; 3]>,
    pub intensity: Option<[f32; 3]>,
    /// sun: the direction towards the sun, and the irradiance it gives a surface facing it.
    pub direction: Option<[f32; 3]>,
    pub irradiance: Option<[f32; 3]>,
    /// environment: a lat-long EXR (or PNG) and a factor on its radiance.
    pub file: Option<String>,
    pub scale: Option<f32>,
}

/// Line and column (1-based) of a byte offset.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(offset, |nl| offset - nl - 1) + 1;
    (line, col)
}

/// `file:line:col: error: message`, then the source line and a caret (the whole file when
/// there is no place).
pub fn located(file: &str, text: &str, span: Option<Range<usize>>, message: &str) -> SceneError {
    match span {
        Some(span) if !text.is_empty() => {
            let (line, col) = line_col(text, span.start);
            let src = text.lines().nth(line - 1).unwrap_or("");
            let width = text[span.start.min(text.len())..span.end.min(text.len())].lines().next().map_or(1, |s| s.chars().count().max(1));
            let snippet = format!("\n{line:>5} | {src}\n      | {}{}", " ".repeat(col - 1), "^".repeat(width.min(src.len().saturating_sub(col - 1)).max(1)));
            SceneError::At { file: file.to_string(), line, col, message: message.to_string(), snippet }
        }
        _ => SceneError::whole(file, message),
    }
}

/// Parses the text; on failure returns the located message.
pub fn parse(file: &str, text: &str) -> Result<SceneFile, SceneError> {
    toml::from_str::<SceneFile>(text).map_err(|e| located(file, text, e.span(), &with_key(text, e.span(), e.message().trim())))
}

/// The dotted key whose value lies at `span` (`render.width` for the `"abc"` of `width =
/// "abc"` under `[render]`), when the span is the value of a `key = value` line.
pub fn key_at(text: &str, span: Option<Range<usize>>) -> Option<String> {
    let start = span?.start.min(text.len());
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line = &text[line_start..];
    let eq = line.find('=')?;
    if line_start + eq >= start {
        return None;
    }
    let key = line[..eq].trim().trim_matches('"');
    if key.is_empty() || key.starts_with('[') || key.starts_with('#') {
        return None;
    }
    let table = text[..line_start].lines().rev().map(str::trim).find(|l| l.starts_with('[')).map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    Some(match table {
        Some(t) if !t.is_empty() => format!("{t}.{key}"),
        _ => key.to_string(),
    })
}

/// `message` prefixed by the key it is about, when that is known.
fn with_key(text: &str, span: Option<Range<usize>>, message: &str) -> String {
    match key_at(text, span) {
        Some(key) if !message.contains(&format!("`{key}`")) => format!("key `{key}`: {message}"),
        _ => message.to_string(),
    }
}

/// Whether `text` is a decimal integer outside TOML's 64-bit range (that TOML did not read).
fn is_out_of_range_integer(text: &str) -> bool {
    let text = text.trim();
    let negative = text.starts_with('-');
    let digits: String = text.trim_start_matches(['+', '-']).chars().filter(|&c| c != '_').collect();
    if digits.is_empty() || !digits.chars().all(|c| c.is_ascii_digit()) || (digits.len() > 1 && digits.starts_with('0')) {
        return false;
    }
    let limit = if negative { MAX_INTEGER as u128 + 1 } else { MAX_INTEGER as u128 };
    digits.parse::<u128>().map_or(true, |n| n > limit)
}

/// Parses the text after applying `--set key.path=value` overrides (each a TOML value; a
/// bare word is taken as a string).
pub fn parse_with_overrides(file: &str, text: &str, overrides: &[(String, String)]) -> Result<SceneFile, SceneError> {
    let first = parse(file, text)?;
    if overrides.is_empty() {
        return Ok(first);
    }
    let mut table: toml::Table = toml::from_str(text).map_err(|e| located(file, text, e.span(), e.message().trim()))?;
    for (key, value) in overrides {
        let parsed: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {value}")) {
            Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(value.clone())),
            // Digits that are no TOML integer are one out of its range, not a word.
            Err(_) if is_out_of_range_integer(value) => {
                let message = if value.trim().starts_with('-') { format!("{} is below -2^63, the smallest integer a scene file holds", value.trim()) } else { too_large(value.trim().trim_start_matches('+')) };
                return Err(SceneError::Set { key: key.clone(), value: value.clone(), message });
            }
            Err(_) => toml::Value::String(value.clone()),
        };
        let parts: Vec<&str> = key.split('.').collect();
        let mut cur = &mut table;
        for part in &parts[..parts.len() - 1] {
            let entry = cur.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
            cur = entry.as_table_mut().ok_or_else(|| SceneError::Set { key: key.clone(), value: value.clone(), message: format!("`{part}` is not a table in {file}") })?;
        }
        cur.insert(parts[parts.len() - 1].to_string(), parsed);
    }
    let text2 = toml::to_string(&table).map_err(|e| SceneError::SetToml(e.to_string()))?;
    toml::from_str::<SceneFile>(&text2).map_err(|e| SceneError::AfterSet { file: file.to_string(), set: overrides.to_vec(), message: with_key(&text2, e.span(), e.message().trim()) })
}

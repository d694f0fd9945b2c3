//! `shadecut eval FILE [--engine interp|jit] [--set NAME=VALUE]...`: one JSON line in, one out.
//!
//! Input keys: `variant` ("point", "s2", "s3"; default "point") and the predefined inputs
//! `P N Ng I L dPdu S T`. A vector is `[x, y, z]`, a lifted vector `[[lo, hi], [lo, hi], [lo, hi]]`,
//! a lifted float `[lo, hi]`; a lifted input may also be given as a point. Numbers may be the
//! strings "inf", "-inf", "nan". Output: `{"value": [r, g, b]}` or `{"lo": [...], "hi": [...]}`,
//! numbers in the shortest text that reads back as the same binary32. A blank input line gets
//! a blank output line, so output line N answers input line N.

use std::io::{BufRead, Read, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use clap::{Args, ValueEnum};
use serde_json::Value as Json;
use shadecut::compile::{self, Shader};
use shadecut::abi::{BoxInputs, PointInputs, Variant};
use shadecut::interp;
use shadecut::ir::{Input, Ty};
use shadecut::jit::JitShader;
use shadecut_runtime::Interval;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Engine {
    Interp,
    Jit,
}

#[derive(Args)]
pub struct EvalArgs {
    /// The shader file.
    file: PathBuf,
    /// Which engine evaluates the shader.
    #[arg(long, value_enum, default_value = "jit")]
    engine: Engine,
    /// Override a parameter: `--set Kd=0.2,0.5,0.7` or `--set e=40`.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
}

pub fn run(args: EvalArgs) -> ExitCode {
    let shader = match compile::compile_file(&args.file) {
        Ok(s) => Arc::new(s),
        Err(e) => {
            eprint!("{}", e.render(super::stderr_is_terminal()));
            return ExitCode::from(1);
        }
    };
    let jit = match args.engine {
        Engine::Interp => None,
        Engine::Jit => match JitShader::from_arc(shader.clone()) {
            Ok(j) => Some(j),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(1);
            }
        },
    };
    let params = match bind_params(&shader, &args.set) {
        Ok(p) => p,
        Err(message) => {
            eprintln!("error: {message}");
            return ExitCode::from(2);
        }
    };
    // The interpreter recurses over nested ifs: run it on the compiler's big stack.
    let ok = shadecut::stack::with_big_stack(|| eval_lines(&shader, jit.as_ref(), &params));
    if ok { ExitCode::SUCCESS } else { ExitCode::from(1) }
}

fn bind_params(shader: &Shader, sets: &[String]) -> Result<Vec<[f32; 3]>, String> {
    let mut params = shader.default_params();
    for text in sets {
        let (name, values) = super::parse_set(text)?;
        let Some(index) = shader.param_index(&name) else {
            let known: Vec<&str> = shader.program.params.iter().map(|p| p.name.as_str()).collect();
            return Err(format!("`{}` has no parameter `{name}` (its parameters: {})", shader.file, if known.is_empty() { "none".to_string() } else { known.join(", ") }));
        };
        params[index] = match (shader.program.params[index].ty, values.as_slice()) {
            (_, [x]) => [*x; 3],
            (Ty::Vec3, [x, y, z]) => [*x, *y, *z],
            _ => return Err(format!("parameter `{name}` is a float: give one number")),
        };
    }
    Ok(params)
}

/// The longest input line `eval` reads: one endless line (`< /dev/zero`) must not take all the
/// memory. An input object is a few hundred bytes.
const MAX_LINE_BYTES: usize = 1 << 20;

/// Reads stdin to the end, or to a line over [`MAX_LINE_BYTES`]. Returns false if any line was
/// bad (each got an error line).
fn eval_lines(shader: &Shader, jit: Option<&JitShader>, params: &[[f32; 3]]) -> bool {
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let mut ok = true;
    let mut bytes = Vec::new();
    for number in 1.. {
        bytes.clear();
        let result = match (&mut input).take(MAX_LINE_BYTES as u64 + 1).read_until(b'\n', &mut bytes) {
            Ok(0) => break,
            Ok(_) if bytes.last() != Some(&b'\n') && bytes.len() > MAX_LINE_BYTES => {
                eprintln!("stdin:{number}: error: the line is longer than the limit of {MAX_LINE_BYTES} bytes; stopping");
                let _ = writeln!(out, "{}", serde_json::json!({ "error": format!("line {number}: longer than {MAX_LINE_BYTES} bytes") }));
                let _ = out.flush();
                return false;
            }
            Ok(_) => match std::str::from_utf8(bytes.strip_suffix(b"\n").unwrap_or(&bytes)) {
                // One output line per input line: a blank line answers with a blank line (it
                // used to give none, so the answers after it no longer lined up).
                Ok(line) if line.trim().is_empty() => Ok(String::new()),
                Ok(line) => eval_line(shader, jit, params, line),
                Err(_) => Err("the line is not valid UTF-8".to_string()),
            },
            Err(e) => Err(format!("cannot read input: {e}")),
        };
        let text = match result {
            Ok(text) => text,
            Err(message) => {
                ok = false;
                eprintln!("stdin:{number}: error: {message}");
                serde_json::json!({ "error": format!("line {number}: {message}") }).to_string()
            }
        };
        if writeln!(out, "{text}").is_err() {
            return false;
        }
    }
    out.flush().is_ok() && ok
}

fn eval_line(shader: &Shader, jit: Option<&JitShader>, params: &[[f32; 3]], line: &str) -> Result<String, String> {
    let json: Json = serde_json::from_str(line).map_err(|e| format!("not valid JSON: {e}"))?;
    let Json::Object(map) = json else { return Err("expected a JSON object".into()) };
    refuse_duplicate_keys(line)?;
    let variant = match map.get("variant") {
        None => Variant::S1,
        Some(Json::String(s)) if s == "point" => Variant::S1,
        Some(Json::String(s)) if s == "s2" => Variant::S2,
        Some(Json::String(s)) if s == "s3" => Variant::S3,
        Some(other) => return Err(format!("`variant` must be \"point\", \"s2\" or \"s3\", found {other}")),
    };
    let mut point = PointInputs::default();
    let mut boxes = BoxInputs::from_point(&point);
    for (key, value) in &map {
        if key == "variant" {
            continue;
        }
        let Some(input) = Input::from_name(key) else {
            return Err(format!("unknown key `{key}` (expected variant, P, N, Ng, I, L, dPdu, S, T)"));
        };
        let lifted = variant.lifts(input);
        let context = |e: String| format!("`{key}`: {e}");
        match input.ty() {
            // A point input keeps its exact value (NaN included) for the point variant; a lifted
            // one is read only by the bounding variants.
            Ty::Float => {
                let (p, i) = if lifted {
                    let i = interval_or_point(value).map_err(context)?;
                    (i.lo, i)
                } else {
                    let p = number(value).map_err(context)?;
                    (p, Interval::point(p))
                };
                set_float(&mut point, &mut boxes, input, p, i);
            }
            _ => {
                let (p, b) = if lifted {
                    let b = box_or_point(value).map_err(context)?;
                    (b.map(|i| i.lo), b)
                } else {
                    let p = vector(value).map_err(context)?;
                    (p, p.map(Interval::point))
                };
                set_vector(&mut point, &mut boxes, input, p, b);
            }
        }
    }
    match variant {
        Variant::S1 => {
            let value = match jit {
                Some(jit) => jit.eval(&point, params),
                None => interp::eval_point(&shader.program, &point, params, &shader.textures),
            };
            Ok(format!("{{\"value\": {}}}", numbers(value)))
        }
        v => {
            let (lo, hi) = match jit {
                Some(jit) => jit.bounds(v, &boxes, params).map_err(|e| format!("internal error: {e}"))?,
                None => interp::eval_bounds(&shader.program, shader.lifting(v), &boxes, params, &shader.textures).ok_or("internal error: the bounding variant produced no value")?,
            };
            Ok(format!("{{\"lo\": {}, \"hi\": {}}}", numbers(lo), numbers(hi)))
        }
    }
}

/// Refuses an object (`line`, valid JSON) that gives a key twice: of duplicates serde_json
/// keeps the last, so `{"L": [0, 0, 1], "L": [1, 0, 0]}` evaluated at the second without a word.
fn refuse_duplicate_keys(line: &str) -> Result<(), String> {
    struct Keys;
    impl<'de> serde::de::Visitor<'de> for Keys {
        type Value = ();
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a JSON object")
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
            let mut seen = std::collections::HashSet::new();
            while let Some(key) = map.next_key::<String>()? {
                if !seen.insert(key.clone()) {
                    return Err(serde::de::Error::custom(format!("duplicate key `{key}`")));
                }
                map.next_value::<serde::de::IgnoredAny>()?;
            }
            Ok(())
        }
    }
    struct Object;
    impl<'de> serde::Deserialize<'de> for Object {
        fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Object, D::Error> {
            deserializer.deserialize_map(Keys).map(|()| Object)
        }
    }
    serde_json::from_str::<Object>(line).map(|_| ()).map_err(|e| {
        let message = e.to_string();
        let what = message.split(" at line ").next().unwrap_or(&message);
        format!("{what} (column {}): give each key once", e.column())
    })
}

fn set_float(point: &mut PointInputs, boxes: &mut BoxInputs, input: Input, value: f32, i: Interval) {
    let (p, b) = match input {
        Input::S => (&mut point.s, &mut boxes.s),
        _ => (&mut point.t, &mut boxes.t),
    };
    *p = value;
    *b = i;
}

fn set_vector(point: &mut PointInputs, boxes: &mut BoxInputs, input: Input, value: [f32; 3], v: [Interval; 3]) {
    let (p, b) = match input {
        Input::P => (&mut point.p, &mut boxes.p),
        Input::N => (&mut point.n, &mut boxes.n),
        Input::Ng => (&mut point.ng, &mut boxes.ng),
        Input::I => (&mut point.i, &mut boxes.i),
        Input::L => (&mut point.l, &mut boxes.l),
        _ => (&mut point.dpdu, &mut boxes.dpdu),
    };
    *p = value;
    *b = v;
}

/// A JSON number read as binary32 directly from its text (no rounding through f64).
fn number(value: &Json) -> Result<f32, String> {
    match value {
        Json::Number(n) => n.to_string().parse::<f32>().map_err(|_| format!("bad number {n}")),
        Json::String(s) if s == "inf" => Ok(f32::INFINITY),
        Json::String(s) if s == "-inf" => Ok(f32::NEG_INFINITY),
        Json::String(s) if s == "nan" => Ok(f32::NAN),
        other => Err(format!("expected a number, found {other}")),
    }
}

fn vector(value: &Json) -> Result<[f32; 3], String> {
    match value {
        Json::Array(items) if items.len() == 3 => Ok([number(&items[0])?, number(&items[1])?, number(&items[2])?]),
        other => Err(format!("expected a vector [x, y, z], found {other}")),
    }
}

fn interval(value: &Json) -> Result<Interval, String> {
    match value {
        Json::Array(items) if items.len() == 2 => {
            let (lo, hi) = (number(&items[0])?, number(&items[1])?);
            if lo.is_nan() || hi.is_nan() || lo > hi {
                return Err(format!("[{lo}, {hi}] is not an interval (need lo <= hi, no nan)"));
            }
            Ok(Interval::new(lo, hi))
        }
        other => Err(format!("expected an interval [lo, hi], found {other}")),
    }
}

fn interval_or_point(value: &Json) -> Result<Interval, String> {
    match value {
        Json::Array(_) => interval(value),
        _ => Ok(Interval::point(number(value)?)),
    }
}

fn box_or_point(value: &Json) -> Result<[Interval; 3], String> {
    match value {
        Json::Array(items) if items.len() == 3 && items.iter().all(|i| matches!(i, Json::Array(_))) => Ok([interval(&items[0])?, interval(&items[1])?, interval(&items[2])?]),
        Json::Array(items) if items.len() == 3 => Ok(vector(value)?.map(Interval::point)),
        other => Err(format!("expected a box [[lo, hi], [lo, hi], [lo, hi]], found {other}")),
    }
}

/// The shortest decimal text that reads back as the same binary32; non-finite as strings.
pub fn format_number(x: f32) -> String {
    if x.is_nan() {
        return "\"nan\"".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "\"inf\"".into() } else { "\"-inf\"".into() };
    }
    let text = format!("{x:?}");
    text.strip_suffix(".0").map(str::to_string).unwrap_or(text)
}

fn numbers(v: [f32; 3]) -> String {
    format!("[{}, {}, {}]", format_number(v[0]), format_number(v[1]), format_number(v[2]))
}

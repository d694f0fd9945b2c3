//! Shader parameters as the look page edits them: each material's parameters from its shader's
//! declarations (type, default, current value, a slider range guessed from the default), and
//! setting one, which changes the material's run-time values and compiles nothing.

use serde::Serialize;

use crate::ir::Ty;
use crate::render::material::{AnalyticModel, Material};

/// One parameter of one material, for a control on the page.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParamInfo {
    pub name: String,
    /// `float` (a slider) or `color` (a colour picker; any three-component type).
    pub kind: &'static str,
    pub default: [f32; 3],
    pub value: [f32; 3],
    /// The slider's range, guessed from the default.
    pub min: f32,
    pub max: f32,
}

/// A material and its parameters.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MaterialInfo {
    pub name: String,
    pub shader: String,
    pub params: Vec<ParamInfo>,
}

/// Every material's parameters, in the scene's material order.
pub fn materials(list: &[Material]) -> Vec<MaterialInfo> {
    list.iter()
        .map(|m| {
            let shader = m.shader.shader();
            let params = shader
                .program
                .params
                .iter()
                .zip(&m.params)
                .map(|(p, v)| {
                    let (min, max) = range(p.default[0]);
                    ParamInfo { name: p.name.clone(), kind: if p.ty == Ty::Float { "float" } else { "color" }, default: p.default, value: *v, min, max }
                })
                .collect();
            MaterialInfo { name: m.name.clone(), shader: shader.file.clone(), params }
        })
        .collect()
}

/// A slider range with the default inside it: [0, 1] for a default up to 0.5 (a weight or
/// reflectance), [0, 2 d] for a larger one (a gain, an exponent), [2 d, -2 d] below 0.
fn range(default: f32) -> (f32, f32) {
    if (0.0..=0.5).contains(&default) {
        (0.0, 1.0)
    } else if default > 0.5 {
        (0.0, 2.0 * default)
    } else {
        (2.0 * default, -2.0 * default)
    }
}

/// Sets parameter `param` of material `material` to `value` (one number for a float, one or
/// three for a colour). Refuses an unknown material or parameter and values that are not
/// finite; the material's analytic model, if any, is rebuilt from the new values.
pub fn set(materials: &mut [Material], material: &str, param: &str, value: &[f32]) -> Result<(), String> {
    let m = materials.iter_mut().find(|m| m.name == material).ok_or_else(|| format!("no material `{material}`"))?;
    let shader = m.shader.shader();
    let i = shader.param_index(param).ok_or_else(|| format!("material `{material}`: the shader {} has no parameter `{param}`", shader.file))?;
    if !value.iter().all(|v| v.is_finite()) {
        return Err(format!("material `{material}`: parameter `{param}`: the value must be finite"));
    }
    let is_float = shader.program.params[i].ty == Ty::Float;
    let v = match value {
        [x] => [*x; 3],
        [r, g, b] if !is_float => [*r, *g, *b],
        _ => return Err(format!("material `{material}`: parameter `{param}` takes {}", if is_float { "one number" } else { "one number or three" })),
    };
    let mut params = m.params.clone();
    params[i] = v;
    let analytic = match &m.analytic {
        Some(a) => Some(AnalyticModel::new(model_name(a), shader, &params).map_err(|e| format!("material `{material}`: {e}"))?),
        None => None,
    };
    m.params = params;
    m.analytic = analytic;
    Ok(())
}

fn model_name(model: &AnalyticModel) -> &'static str {
    match model {
        AnalyticModel::Diffuse { .. } => "diffuse",
        AnalyticModel::Phong { .. } => "phong",
        AnalyticModel::Ward { .. } => "ward",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_cover_the_default() {
        for d in [0.0, 0.5, 1.0, 20.0, -3.0] {
            let (lo, hi) = range(d);
            assert!(lo <= d && d <= hi && lo < hi, "{d}: [{lo}, {hi}]");
            assert!(d == 0.0 || (lo < d && d < hi), "a non-zero default can be moved both ways: {d}: [{lo}, {hi}]");
        }
    }
}

// hair.sl -- Kajiya-Kay hair/fibre reflection, with dPdu as the fibre tangent.
//
// Model (J. T. Kajiya & T. L. Kay, "Rendering Fur with Three Dimensional Textures",
// SIGGRAPH 1989), already cosine-weighted (the KK terms are defined as reflected radiance
// per unit irradiance of a thin cylinder, so there is no separate cos(N, L) factor):
//   s1 = Kd / PI * sin(t, l)
//      + Ks * (p + 2) / (2 PI) * max(cos(t, li) cos(t, v) + sin(t, l) sin(t, v), 0)^p
// with t = dPdu, v = -I (towards the viewer), sin(t, x) = sqrt(max(1 - (t.x)^2, 0)), and
// li = -L the direction in which the light TRAVELS. Written with L (towards the light) the
// cosine of the angle between v and the specular cone is
//   sin(t, L) sin(t, v) - (t.L)(t.v),
// which peaks on the mirror cone t.v = -t.L; the textbook "+" form assumes the incident
// (travelling) light direction, which is what li is here.
//
// Choices (KK is empirical, not energy conserving):
//   - The 1/PI on the diffuse term and the Phong-like (p + 2) / (2 PI) on the specular term
//     only put the model on the same scale as the other shaders; they are heuristic.
//   - The specular cosine is computed as cos(acos(cos(t, li)) - acos(cos(t, v))): the same
//     value (to rounding), with each input once (see below).
//   - NO cut-off on dot(N, L): a fibre is lit from every side, so lights behind the base
//     surface still light it (KK has no surface normal). Use the base surface's own
//     shadowing if that is not wanted.
//
// Parameters:
//   Kd        diffuse fibre colour. Default color(0.35, 0.22, 0.12) (brown hair).
//   Ks        specular colour. Default color(0.25).
//   exponent  specular exponent p (> 0). Default 48.
color hair(color Kd = color(0.35, 0.22, 0.12), color Ks = color(0.25), float exponent = 48)
{
    vector tn = dPdu;
    float cos_tl = dot(tn, L);
    float sin_tl = sqrt(max(1 - cos_tl * cos_tl, 0));
    float cos_tv = -dot(tn, I);
    float cos_tli = -cos_tl;
    // The cone cosine cos(t, li) cos(t, v) + sin(t, l) sin(t, v) is cos(theta_li - theta_v)
    // of the angles to the tangent: written so, each input appears once, and its bound over
    // a cluster of light directions is the cosine of the angles' nearest approach. The
    // product form meets cos_tl twice (in cos_tli and in sin_tl), and interval arithmetic
    // pairs their extremes as if they were independent: on the fur of scenes/fur-10m.toml
    // that bound made mdlc's cut 15x larger (docs/PERFORMANCE.md). The clamps keep acos in
    // its domain where rounding puts |t.L| past 1.
    float c = max(cos(acos(clamp(cos_tli, -1, 1)) - acos(clamp(cos_tv, -1, 1))), 0);
    float lobe = (exponent + 2) / (2 * PI) * pow(c, exponent);
    return Kd / PI * sin_tl + Ks * lobe;
}

// uber.sl -- an uber-shader: Lambert base plus optional GGX specular, Disney-style sheen,
// clear coat and rim light, each switched on by a float parameter (> 0.5 = on).
//
// BRDF, with v = -I, h = normalize(l + v), fw = (1 - v.h)^5 (Schlick weight):
//   base      = Kd / PI
//   sheen     = sheen * sheen_color * fw                             (Burley 2012, Disney BRDF)
//   specular  : F = Ks + (1 - Ks) fw;  base <- base * (1 - F) + F D(h) Vis(l, v)
//               GGX D and height-correlated Smith Vis, alpha = roughness^2 (see ggx.sl)
//   clearcoat : Fc = 0.04 + 0.96 fw;   f <- f * (1 - clearcoat Fc) + clearcoat Fc D_c Vis_c
//               (GGX, alpha = clearcoat_roughness^2; the layers below are attenuated by the
//               coat's F(v.h): energy conserving only away from grazing views, tests/brdf_furnace.rs)
//   rim       = rim_color / PI * ((rim_width - n.v) / rim_width)^rim_power   for n.v < rim_width
//               (a non-physical artistic grazing-view highlight)
// Returns: s1 = f_r * dot(N, L); 0 when the light is below the surface. Written as
// (the parts without a lobe) * dot(N, L) + (the lobes times dot(N, L), with the cosine divided
// into the visibility term as ggx.sl does): the same value, but the light cosine appears
// once per term, so that a bound over a cluster of light directions (which spans cos_i down
// to 0) does not pair the visibility's largest value, at cos_i's lower end, with cos_i's
// upper end. On the über ball of scenes/tableau-paper.toml this cut mdlc's pairs per pixel
// from 26,547 to 4,557 (docs/PERFORMANCE.md).
//
// Control flow exercised: early return for light below the surface; early return for the
// pure-diffuse configuration; uniform branches per feature; a data-dependent branch nested
// in a uniform one (rim) and a data-dependent early return inside it; helpers calling a
// helper.
//
// Parameters:
//   Kd                   diffuse albedo. Default color(0.8).
//   use_specular         1 = GGX specular on. Default 1.
//   Ks                   specular F0. Default color(0.04).
//   roughness            perceptual roughness of the specular lobe. Default 0.4.
//   use_clearcoat        1 = clear coat on. Default 0.
//   clearcoat            clear-coat coverage in [0, 1]. Default 1.
//   clearcoat_roughness  perceptual roughness of the coat. Default 0.1.
//   use_sheen            1 = sheen on. Default 0.
//   sheen                sheen strength in [0, 1]. Default 0.5.
//   sheen_color          sheen tint. Default color(1).
//   use_rim              1 = rim light on. Default 0.
//   rim_color            rim colour. Default color(0.3).
//   rim_width            n.v below which the rim appears, in (0, 1]. Default 0.3.
//   rim_power            falloff exponent of the rim. Default 2.

float ggx_d(float nh, float a2)
{
    float d = nh * nh * (a2 - 1) + 1;
    return a2 / (PI * d * d);
}

// Height-correlated Smith visibility times the light cosine, Vis * cos_i, with cos_i divided
// out of the first root (as ggx.sl): the same value, with cos_i once, so that its bound stays
// tight where cos_i spans [0, 1].
float smith_vis_cos(float cos_i, float cos_o, float a2)
{
    float gl = cos_o * sqrt((1 - a2) + a2 / (cos_i * cos_i));
    float gv = sqrt(cos_o * cos_o * (1 - a2) + a2);
    return 0.5 / (gl + gv);
}

// D * Vis * cos_i of a GGX lobe.
float microfacet_cos(float nh, float cos_i, float cos_o, float rough)
{
    float a = max(rough * rough, 1e-3);
    float a2 = a * a;
    return ggx_d(nh, a2) * smith_vis_cos(cos_i, cos_o, a2);
}

color uber(color Kd = color(0.8),
           float use_specular = 1; color Ks = color(0.04); float roughness = 0.4;
           float use_clearcoat = 0; float clearcoat = 1; float clearcoat_roughness = 0.1;
           float use_sheen = 0; float sheen = 0.5; color sheen_color = color(1);
           float use_rim = 0; color rim_color = color(0.3); float rim_width = 0.3;
           float rim_power = 2)
{
    float NdotL = dot(N, L);
    if (NdotL <= 0)
        return color(0);
    // The BRDF as a part times the light cosine (`d`) plus lobes that carry it (`s`).
    color d = Kd / PI;
    if (use_specular < 0.5 && use_clearcoat < 0.5 && use_sheen < 0.5 && use_rim < 0.5)
        return d * NdotL;
    color s = color(0);
    vector V = -I;
    float NdotV = max(dot(N, V), 1e-4);
    vector H = normalize(L + V);
    float NdotH = max(dot(N, H), 0);
    float m = clamp(1 - dot(V, H), 0, 1);
    float m2 = m * m;
    float fw = m2 * m2 * m;
    if (use_sheen > 0.5)
        d += sheen * sheen_color * fw;
    if (use_specular > 0.5) {
        color F = Ks + (1 - Ks) * fw;
        d = d * (1 - F);
        s = F * microfacet_cos(NdotH, NdotL, NdotV, roughness);
    }
    if (use_clearcoat > 0.5) {
        float Fc = clearcoat * (0.04 + 0.96 * fw);
        d = d * (1 - Fc);
        s = s * (1 - Fc) + Fc * microfacet_cos(NdotH, NdotL, NdotV, clearcoat_roughness);
    }
    if (use_rim < 0.5)
        return d * NdotL + s;
    if (NdotV >= rim_width)
        return d * NdotL + s;
    float t = (rim_width - NdotV) / rim_width;
    if (t > 0) {
        d += rim_color / PI * pow(t, rim_power);
    }
    return d * NdotL + s;
}

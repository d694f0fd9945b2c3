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
// Returns: s1 = f_r * dot(N, L); 0 when the light is below the surface.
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

float smith_vis(float cos_i, float cos_o, float a2)
{
    float gl = cos_o * sqrt(cos_i * cos_i * (1 - a2) + a2);
    float gv = cos_i * sqrt(cos_o * cos_o * (1 - a2) + a2);
    return 0.5 / (gl + gv);
}

// D * Vis for a perceptual roughness (calls the two helpers above).
float microfacet(float nh, float cos_i, float cos_o, float rough)
{
    float a = max(rough * rough, 1e-3);
    float a2 = a * a;
    return ggx_d(nh, a2) * smith_vis(cos_i, cos_o, a2);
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

    color result = Kd / PI;
    if (use_specular < 0.5 && use_clearcoat < 0.5 && use_sheen < 0.5 && use_rim < 0.5)
        return result * NdotL;

    vector V = -I;
    float NdotV = max(dot(N, V), 1e-4);
    vector H = normalize(L + V);
    float NdotH = max(dot(N, H), 0);
    float m = clamp(1 - dot(V, H), 0, 1);
    float m2 = m * m;
    float fw = m2 * m2 * m;

    if (use_sheen > 0.5)
        result += sheen * sheen_color * fw;

    if (use_specular > 0.5) {
        color F = Ks + (1 - Ks) * fw;
        result = result * (1 - F) + F * microfacet(NdotH, NdotL, NdotV, roughness);
    }

    if (use_clearcoat > 0.5) {
        float Fc = clearcoat * (0.04 + 0.96 * fw);
        float coat = microfacet(NdotH, NdotL, NdotV, clearcoat_roughness);
        result = result * (1 - Fc) + Fc * coat;
    }

    if (use_rim < 0.5)
        return result * NdotL;

    // rim light: only at grazing view angles
    if (NdotV >= rim_width)
        return result * NdotL;
    float t = (rim_width - NdotV) / rim_width;
    if (t > 0) {
        result += rim_color / PI * pow(t, rim_power);
    }
    return result * NdotL;
}

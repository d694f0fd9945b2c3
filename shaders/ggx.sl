// ggx.sl -- Cook-Torrance microfacet BRDF: GGX normal distribution, height-correlated
// Smith masking-shadowing, Schlick Fresnel, plus a Fresnel-weighted Lambert base.
//
// BRDF (Cook & Torrance 1982; Walter, Marschner, Li & Torrance, "Microfacet Models for
// Refraction through Rough Surfaces", EGSR 2007; Heitz, "Understanding the Masking-Shadowing
// Function in Microfacet-Based BRDFs", JCGT 2014; Schlick 1994):
//   f_r = Kd * (1 - F) / PI + D(h) * G2(l, v) * F / (4 cos_i cos_o)
//   D(h)  = a^2 / (PI * ((n.h)^2 (a^2 - 1) + 1)^2)                  (GGX / Trowbridge-Reitz)
//   G2 / (4 cos_i cos_o) = 0.5 / (cos_o sqrt(cos_i^2 (1 - a^2) + a^2)
//                                + cos_i sqrt(cos_o^2 (1 - a^2) + a^2))
//         (HEIGHT-CORRELATED Smith G2 for GGX, written as the visibility term)
//   F     = F0 + (1 - F0) (1 - v.h)^5                                (Schlick)
// with a = roughness^2 (perceptual roughness, clamped to >= 1e-3), cos_i = n.l,
// cos_o = n.v, v = -I, h = normalize(l + v).
// Returns: s1 = f_r * cos_i; 0 when the light is below the surface.
//
// Parameters:
//   roughness  perceptual roughness in [0, 1]; alpha = roughness^2. Default 0.3.
//   F0         specular reflectance at normal incidence. Default color(0.04) (a dielectric
//              of index ~1.5); use the metal's colour and Kd = 0 for metals.
//   Kd         diffuse albedo of the base, weighted by (1 - F). Default color(0.8).

// GGX / Trowbridge-Reitz distribution of microfacet normals.
float ggx_d(float nh, float a2)
{
    float d = nh * nh * (a2 - 1) + 1;
    return a2 / (PI * d * d);
}

// Height-correlated Smith visibility times the cosine, V cos_i = G2 / (4 cos_o).
float smith_vis_cos(float cos_i, float cos_o, float a2)
{
    // V * cos_i with cos_i divided out of the first root: the same value, written so that
    // interval bounds stay tight when cos_i spans [0, 1] (cos_i appears once).
    float gl = cos_o * sqrt((1 - a2) + a2 / (cos_i * cos_i));
    float gv = sqrt(cos_o * cos_o * (1 - a2) + a2);
    return 0.5 / (gl + gv);
}

// Schlick's approximation of the Fresnel reflectance.
color schlick(color f0, float u)
{
    float m = clamp(1 - u, 0, 1);
    float m2 = m * m;
    return f0 + (1 - f0) * (m2 * m2 * m);
}

color ggx(float roughness = 0.3, color F0 = color(0.04), color Kd = color(0.8))
{
    float NdotL = dot(N, L);
    if (NdotL <= 0)
        return color(0);
    vector V = -I;
    float NdotV = max(dot(N, V), 1e-4);
    vector H = normalize(L + V);
    float NdotH = max(dot(N, H), 0);
    float VdotH = max(dot(V, H), 0);
    float a = max(roughness * roughness, 1e-3);
    float a2 = a * a;
    color F = schlick(F0, VdotH);
    color spec = F * (ggx_d(NdotH, a2) * smith_vis_cos(NdotL, NdotV, a2));
    return Kd * (1 - F) / PI * NdotL + spec;
}

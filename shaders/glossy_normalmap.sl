// glossy_normalmap.sl -- normalised Blinn-Phong with Schlick Fresnel, shaded with a
// procedurally bumped normal.
//
// Normal perturbation (a "procedural normal map"):
//   Nb = faceforward(normalize(N + bump_strength * (vnoise(P * bump_freq) - 0.5)), I)
// BRDF, evaluated with Nb (Blinn 1977; Schlick 1994):
//   F   = Ks + (1 - Ks) (1 - v.h)^5
//   f_r = Kd (1 - F) / PI + F (n + 8) / (8 PI) max(Nb.h, 0)^n,   h = normalize(L - I)
// Returns: s1 = f_r * max(dot(Nb, L), 0), and 0 whenever the light is below the TRUE surface
// (dot(N, L) <= 0), so the bumps never let light leak through the geometry.
//
// Parameters:
//   Kd             diffuse albedo. Default color(0.5).
//   Ks             specular reflectance at normal incidence (F0). Default color(0.05).
//   exponent       Blinn exponent n. Default 120.
//   bump_freq      frequency of the bumps (per world unit). Default 12.
//   bump_strength  tilt of the normal; 0 = flat. Default 0.5.

// The shading normal nn tilted by vector noise, renormalised.
normal bump_normal(normal nn, point p, float freq, float strength)
{
    return normalize(nn + strength * (vnoise(p * freq) - 0.5));
}

// Schlick's Fresnel approximation.
color schlick(color f0, float cos_theta)
{
    float m = clamp(1 - cos_theta, 0, 1);
    float m2 = m * m;
    return f0 + (1 - f0) * (m2 * m2 * m);
}

color glossy_normalmap(color Kd = color(0.5), color Ks = color(0.05), float exponent = 120,
                       float bump_freq = 12, float bump_strength = 0.5)
{
    if (dot(N, L) <= 0)
        return color(0);
    normal Nb = faceforward(bump_normal(N, P, bump_freq, bump_strength), I);
    float NdotL = max(dot(Nb, L), 0);
    vector V = -I;
    vector H = normalize(L + V);
    float NdotH = max(dot(Nb, H), 0);
    color F = schlick(Ks, dot(V, H));
    float lobe = (exponent + 8) / (8 * PI) * pow(NdotH, exponent);
    return (Kd * (1 - F) / PI + F * lobe) * NdotL;
}

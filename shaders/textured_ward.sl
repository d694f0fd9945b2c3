// textured_ward.sl -- spatially varying anisotropic Ward BRDF driven by two textures.
//
// BRDF: the anisotropic Ward model with Ward's original 1992 normalisation, in the
// cosine-weighted form (see ward.sl for the formula and the cos_i cancellation):
//   s1 = Kd / PI * cos_i + Ks' / (4 PI ax ay) * sqrt(cos_i / cos_o)
//        * exp(-((h.X / ax)^2 + (h.Y / ay)^2) / (h.N)^2)
// with the material read from textures at (S * tiling, T * tiling):
//   textures/albedo.png  (sRGB colour)  albedo A
//   textures/aniso.png   (data)         r -> ax = mix(alpha_min, alpha_max, r)
//                                       g -> ay = mix(alpha_min, alpha_max, g)
//                                       b -> specular mask m
//   Ks' = Ks * m,   Kd = A * (1 - Ks')   (so Kd + Ks' <= 1 wherever A <= 1)
// X = dPdu orthogonalised against N, Y = cross(N, X).
// Returns 0 when the light is below the surface.
//
// Parameters:
//   Ks         peak specular albedo, scaled by the mask. Default color(0.3).
//   alpha_min  roughness where the aniso map is 0 (> 0). Default 0.05.
//   alpha_max  roughness where the aniso map is 1. Default 0.5.
//   tiling     repeats of the textures per unit of S and T. Default 1.

float ward_spec(vector h, vector nn, vector tx, vector ty, float cos_i, float cos_o,
                float ax, float ay)
{
    float hx = dot(h, tx) / ax;
    float hy = dot(h, ty) / ay;
    float hn = max(dot(h, nn), 1e-4);
    float e = -(hx * hx + hy * hy) / (hn * hn);
    return exp(e) * sqrt(cos_i / cos_o) / (4 * PI * ax * ay);
}

color textured_ward(color Ks = color(0.3), float alpha_min = 0.05, float alpha_max = 0.5,
                    float tiling = 1)
{
    float NdotL = dot(N, L);
    if (NdotL <= 0)
        return color(0);

    float ss = S * tiling;
    float tt = T * tiling;
    color albedo = texture("textures/albedo.png", ss, tt);
    color aniso = texture("textures/aniso.png", ss, tt);
    float ax = mix(alpha_min, alpha_max, aniso.r);
    float ay = mix(alpha_min, alpha_max, aniso.g);
    color Ksm = Ks * aniso.b;
    color Kd = albedo * (1 - Ksm);

    float NdotV = max(-dot(N, I), 1e-4);
    vector X = normalize(dPdu - dot(dPdu, N) * N);
    vector Y = cross(N, X);
    float spec = ward_spec(L - I, N, X, Y, NdotL, NdotV, ax, ay);
    return Kd / PI * NdotL + Ksm * spec;
}

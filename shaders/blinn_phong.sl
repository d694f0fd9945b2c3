// blinn_phong.sl -- normalised Blinn-Phong BRDF.
//
// BRDF (Blinn 1977; normalisation after Akenine-Moller, Haines & Hoffman, "Real-Time
// Rendering", 3rd ed., 7.6):
//   f_r = Kd / PI + Ks * (n + 8) / (8 PI) * max(dot(N, H), 0)^n
// with the half vector H = normalize(L - I) (I points from the eye to P, so -I is the
// direction to the viewer).
// Returns: s1 = f_r * max(dot(N, L), 0); 0 when the light is below the surface.
//
// (n + 8) / (8 PI) is the usual close approximation of the exact normalisation of the
// cosine-weighted half-vector lobe; Kd + Ks <= 1 keeps the BRDF (nearly) energy conserving.
//
// Parameters:
//   Kd        diffuse albedo. Default color(0.6).
//   Ks        specular albedo. Default color(0.3).
//   exponent  Blinn exponent n (> 0). Default 64.
color blinn_phong(color Kd = color(0.6), color Ks = color(0.3), float exponent = 64)
{
    float NdotL = dot(N, L);
    if (NdotL <= 0)
        return color(0);
    vector H = normalize(L - I);
    float NdotH = max(dot(N, H), 0);
    float lobe = (exponent + 8) / (8 * PI) * pow(NdotH, exponent);
    return (Kd / PI + Ks * lobe) * NdotL;
}

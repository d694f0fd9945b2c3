// phong.sl -- modified (energy-normalised) Phong BRDF.
//
// BRDF (Lewis 1994, "Making Shaders More Physically Plausible"; Lafortune & Willems 1994):
//   f_r = Kd / PI + Ks * (n + 2) / (2 PI) * max(dot(R, L), 0)^n
// with R = reflect(I, N) the mirror direction of the view ray.
// Returns: s1 = f_r * max(dot(N, L), 0); 0 when the light is below the surface.
//
// The (n + 2) / (2 PI) factor makes the cosine-weighted lobe integrate to at most 1 for the
// normal-incidence case, so Kd + Ks <= 1 keeps the BRDF energy conserving.
//
// Parameters:
//   Kd        diffuse albedo. Default color(0.6).
//   Ks        specular albedo. Default color(0.3). Keep Kd + Ks <= 1.
//   exponent  Phong exponent n (> 0); larger is sharper. Default 32.
color phong(color Kd = color(0.6), color Ks = color(0.3), float exponent = 32)
{
    float NdotL = dot(N, L);
    if (NdotL <= 0)
        return color(0);
    vector R = reflect(I, N);
    float RdotL = max(dot(R, L), 0);
    float lobe = (exponent + 2) / (2 * PI) * pow(RdotL, exponent);
    return (Kd / PI + Ks * lobe) * NdotL;
}

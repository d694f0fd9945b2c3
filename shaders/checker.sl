// checker.sl -- checkerboard of two Lambertian colours in texture space.
//
// Pattern: c = mod(floor(S * freq) + floor(T * freq), 2)   (0 or 1)
//          Kd = c < 0.5 ? Kd1 : Kd2
// BRDF: f_r = Kd / PI (Lambert).
// Returns: s1 = f_r * max(dot(N, L), 0); 0 when the light is below the surface.
//
// Parameters:
//   Kd1   albedo of the even squares. Default color(0.8).
//   Kd2   albedo of the odd squares. Default color(0.1).
//   freq  squares per unit of S and of T. Default 8.
color checker(color Kd1 = color(0.8), color Kd2 = color(0.1), float freq = 8)
{
    float NdotL = dot(N, L);
    if (NdotL <= 0)
        return color(0);
    float c = mod(floor(S * freq) + floor(T * freq), 2);
    color Kd = c < 0.5 ? Kd1 : Kd2;
    return Kd / PI * NdotL;
}

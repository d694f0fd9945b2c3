// diffuse.sl -- Lambertian diffuse reflection.
//
// BRDF:    f_r = Kd / PI                        (Lambert 1760)
// Returns: s1 = f_r * cos(N, L) = Kd * max(dot(N, L), 0) / PI
//
// Energy conserving for every Kd <= 1: the cosine-weighted hemisphere integral of
// 1/PI is exactly 1.
//
// Parameters:
//   Kd  diffuse albedo (reflectance), per channel in [0, 1]. Default color(0.8).
color diffuse(color Kd = color(0.8))
{
    return Kd * max(dot(N, L), 0) / PI;
}

// wood.sl -- procedural wood: concentric growth rings around an axis, on a Lambertian base.
//
// Pattern (after Peachey, "Solid Texturing of Complex Surfaces", SIGGRAPH 1985):
//   r     = distance of P from the axis (through center, along world y)
//           + noise_amp * (2 noise(P * noise_freq) - 1)           (wobbly rings)
//   rings = r * ring_freq
//   ring  = mod(rings, 1)                  (position inside one ring, 0 = early wood)
//   id    = floor(rings)                   (which ring: varies its shade slightly)
//   Kd    = mix(light_wood, dark_wood, smoothstep(0.55, 0.9, ring)) * (0.85 + 0.3 noise(0.37 id))
// BRDF: f_r = Kd / PI (Lambert).
// Returns: s1 = f_r * max(dot(N, L), 0); 0 when the light is below the surface.
// Kd stays <= 1.15 * max(light_wood, dark_wood); keep the colours below ~0.85 for energy
// conservation.
//
// Parameters:
//   light_wood  colour of the early (spring) wood. Default color(0.72, 0.5, 0.29).
//   dark_wood   colour of the late (summer) wood. Default color(0.38, 0.21, 0.09).
//   center      a point on the ring axis; the axis is parallel to world y. Default point(0).
//   ring_freq   rings per world unit of radius. Default 8.
//   noise_freq  frequency of the ring distortion. Default 2.
//   noise_amp   amplitude of the ring distortion, in world units. Default 0.05.
color wood(color light_wood = color(0.72, 0.5, 0.29), color dark_wood = color(0.38, 0.21, 0.09),
           point center = point(0), float ring_freq = 8,
           float noise_freq = 2, float noise_amp = 0.05)
{
    float NdotL = dot(N, L);
    if (NdotL <= 0)
        return color(0);
    vector d = P - center;
    float r = sqrt(d.x * d.x + d.z * d.z) + noise_amp * (2 * noise(P * noise_freq) - 1);
    float rings = r * ring_freq;
    float ring = mod(rings, 1);
    float shade = 0.85 + 0.3 * noise(0.37 * floor(rings));
    color Kd = mix(light_wood, dark_wood, smoothstep(0.55, 0.9, ring)) * shade;
    return Kd / PI * NdotL;
}

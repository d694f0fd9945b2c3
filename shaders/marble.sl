// marble.sl -- procedural marble: turbulence-veined diffuse base with an optional glossy
// Blinn-Phong coat.
//
// Pattern (Perlin, "An Image Synthesizer", SIGGRAPH 1985):
//   turb = sum_{k=0..3} 0.5^k * |2 noise(Q_k) - 1|,   Q_0 = P * freq, Q_{k+1} = 2 Q_k + offset
//   v    = 0.5 + 0.5 sin(PI * freq * P.x + turbulence * turb)
//   Kd   = mix(vein_color, base_color, smoothstep(0.15, 0.75, v))
// BRDF: f_r = (1 - coat) * Kd / PI + coat * (n + 8) / (8 PI) * max(dot(N, H), 0)^n,
// H = normalize(L - I); the (1 - coat) weight keeps the sum energy conserving.
// Returns: s1 = f_r * max(dot(N, L), 0); 0 when the light is below the surface.
//
// Parameters:
//   base_color     colour of the stone. Default color(0.85, 0.83, 0.78).
//   vein_color     colour of the veins. Default color(0.2, 0.18, 0.17).
//   freq           spatial frequency of the pattern (per world unit). Default 3.
//   turbulence     strength of the vein distortion. Default 4.
//   coat           reflectance of the glossy coat, 0 disables it. Default 0.04.
//   coat_exponent  Blinn exponent of the coat. Default 200.
color marble(color base_color = color(0.85, 0.83, 0.78), color vein_color = color(0.2, 0.18, 0.17),
             float freq = 3, float turbulence = 4,
             float coat = 0.04, float coat_exponent = 200)
{
    float NdotL = dot(N, L);
    if (NdotL <= 0)
        return color(0);

    // four octaves of turbulence (unrolled at compile time)
    point Q = P * freq;
    float turb = 0;
    float amp = 1;
    for (float i = 0; i < 4; i += 1) {
        turb += amp * abs(2 * noise(Q) - 1);
        Q = Q * 2 + vector(1.7, 9.2, 5.3);
        amp *= 0.5;
    }
    float v = 0.5 + 0.5 * sin(PI * freq * P.x + turbulence * turb);
    color Kd = mix(vein_color, base_color, smoothstep(0.15, 0.75, v));

    color result = (1 - coat) * Kd / PI;
    if (coat > 0) {
        vector H = normalize(L - I);
        float NdotH = max(dot(N, H), 0);
        result += coat * (coat_exponent + 8) / (8 * PI) * pow(NdotH, coat_exponent);
    }
    return result * NdotL;
}

color missing_semicolon(color Kd = color(0.8))
{
    float NdotL = dot(N, L)
    return Kd * max(NdotL, 0) / PI;
}

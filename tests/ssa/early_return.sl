// An early return guards the rest of the shader; falling off the end returns black.
color early_return(color Kd = color(0.8))
{
    float NdotL = dot(N, L);
    if (NdotL <= 0)
        return color(0);
    if (N.z > 0.9)
        return Kd;
    color c = Kd * NdotL;
    if (NdotL > 0.5)
        return c;
}

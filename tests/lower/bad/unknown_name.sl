color f()
{
    return color(Kd * dot(N, L));
}

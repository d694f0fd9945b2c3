color f()
{
    N = normalize(N + L);
    return color(dot(N, L));
}

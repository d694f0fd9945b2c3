color f()
{
    return color(saturate(dot(N, L)));
}

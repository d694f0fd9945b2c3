color f()
{
    float lit = dot(N, L) > 0;
    return color(lit);
}

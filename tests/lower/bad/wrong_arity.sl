color f()
{
    return color(pow(dot(N, L)));
}

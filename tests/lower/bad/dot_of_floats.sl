color f()
{
    return color(dot(L.x, L.y));
}

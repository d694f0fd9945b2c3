color f(float k = L.x)
{
    return color(k);
}

color f()
{
    float x = 1;
    x.y = 2;
    return color(L.x.y);
}

float scale = 2;

color f()
{
    return color(1);
}

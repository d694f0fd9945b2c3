float helper(float x);

color f()
{
    return color(helper(1));
}

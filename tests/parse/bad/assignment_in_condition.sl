color f()
{
    float x = 0;
    if (x = 1) return color(1);
    return color(x);
}

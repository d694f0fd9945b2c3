color f()
{
    float x = 1;
    float x = 2;
    return color(x);
}

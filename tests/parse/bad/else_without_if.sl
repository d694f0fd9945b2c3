color f()
{
    float x = 1;
    else x = 2;
    return color(x);
}

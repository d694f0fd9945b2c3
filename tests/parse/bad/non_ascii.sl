color f()
{
    float café = 1;
    return color(café);
}

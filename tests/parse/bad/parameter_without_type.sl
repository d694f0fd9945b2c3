color f(Kd = 0.5)
{
    return color(Kd);
}

color f(color Kd = color(0.8))
{
    float a = Kd.w;
    return color(a);
}

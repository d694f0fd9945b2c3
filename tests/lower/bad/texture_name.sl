color f(float s = 0)
{
    return texture(s, S, T);
}
